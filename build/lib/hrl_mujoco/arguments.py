"""Arguments as dataclasses (CleanRL style): a line of help per field, and the argparse
builder that turns such a dataclass into a verb's flags.

A field marked ``required=True`` is shown and checked as a required flag (its dataclass
default is then only a placeholder, which the library function behind the verb refuses).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any, Literal, get_args, get_origin, get_type_hints


def arg(default: Any, help: str, **extra: Any) -> Any:
    """A dataclass field carrying its command-line help (and ``required=True`` if it must be
    given on the command line)."""
    return dataclasses.field(default=default, metadata={"help": help, **extra})


def add_dataclass_args(parser: argparse.ArgumentParser, cls: type) -> None:
    """One flag per field: ``--name-with-dashes``; bools are switches, Literals choices, lists
    repeatable flags. Help shows the default once (none for required flags and switches)."""
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        flag = "--" + f.name.replace("_", "-")
        kind, help_text = hints[f.name], f.metadata.get("help", "")
        if kind is bool:
            parser.add_argument(flag, action="store_true", help=help_text)
            continue
        required = bool(f.metadata.get("required"))
        shown = "" if required or f.default is None else f" (default: {f.default})"
        kwargs: dict[str, Any] = {"default": f.default, "help": help_text + shown,
                                  "dest": f.name, "required": required}
        inner = [a for a in get_args(kind) if a is not type(None)]
        listed = get_origin(kind) is list or (inner and get_origin(inner[0]) is list)
        if get_origin(kind) is Literal:
            kwargs["choices"] = get_args(kind)
        elif listed:  # a repeatable flag: --param A --param B
            item = get_args(kind if get_origin(kind) is list else inner[0])[0]
            kwargs.update(action="append", default=None, type=item)
        elif kind in (int, float, str):
            kwargs["type"] = kind
        else:  # Optional[str] and the like
            kwargs["type"] = inner[0] if inner else str
        if "choices" in kwargs or kwargs.get("type") in (int, float):
            kwargs["metavar"] = ("{" + ",".join(map(str, kwargs["choices"])) + "}"
                                 if "choices" in kwargs else f.name.upper())
        parser.add_argument(flag, **kwargs)
