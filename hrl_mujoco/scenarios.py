"""Scenarios by name or from a file, and single fields from the command line.

A scenario is a set of ScenarioConfig fields over the defaults (hrl_mujoco/config.py). The
named presets are listed in PRESETS; a .toml or .json file holds fields by name (optionally
``base = "<preset>"`` for the fields it leaves out). ``--set FIELD=VALUE`` sets one field; the
value is read by the field's type.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from pathlib import Path
from typing import Any

from hrl_mujoco.config import ScenarioConfig

# name: (fields over the defaults, what it is)
PRESETS: dict[str, tuple[dict[str, Any], str]] = {
    "paper": ({}, "the paper's urban lane change (the defaults)"),
}


def preset_fields(name: str) -> dict[str, Any]:
    if name not in PRESETS:
        raise ValueError(f"unknown scenario '{name}' (presets: {', '.join(PRESETS)}; or a "
                         f".toml or .json file of scenario fields)")
    return dict(PRESETS[name][0])


def scenario_fields(spec: str) -> dict[str, Any]:
    """A preset name, or a .toml / .json file of fields (on a ``base`` preset)."""
    if not spec.endswith((".toml", ".json")):
        return preset_fields(spec)
    path = Path(spec)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"cannot read scenario file {path}: {exc.strerror}") from None
    try:
        if path.suffix == ".toml":
            import tomllib

            raw = tomllib.loads(text)
        else:
            raw = json.loads(text)
    except ValueError as exc:  # JSONDecodeError and TOMLDecodeError
        raise ValueError(f"scenario file {path} is not valid {path.suffix[1:].upper()}: "
                         f"{exc}") from None
    if not isinstance(raw, dict):
        raise ValueError(f"scenario file {path} must hold a table of scenario fields")
    fields = preset_fields(str(raw.pop("base", "paper")))
    fields.update(raw)
    try:
        ScenarioConfig.from_overrides(**fields)
    except ValueError as exc:
        raise ValueError(f"scenario file {path}: {exc}") from None
    return fields


_HINTS = typing.get_type_hints(ScenarioConfig)


def parse_value(name: str, text: str) -> Any:
    """``text`` read as scenario field ``name``'s type."""
    kind = _HINTS[name]
    options = [t for t in typing.get_args(kind) if t is not type(None)] or [kind]
    if type(None) in typing.get_args(kind) and text.lower() in ("none", "null"):
        return None
    for t in options:
        try:
            if t is bool:
                if text.lower() in ("true", "1", "yes"):
                    return True
                if text.lower() in ("false", "0", "no"):
                    return False
                continue
            if t is int:
                return int(text)
            if t is float:
                return float(text)
            if t is str:
                return text
        except ValueError:
            continue
    raise ValueError(f"--set {name}={text}: not a valid {' or '.join(t.__name__ for t in options)}")


def parse_set(items: list[str]) -> dict[str, Any]:
    """['FIELD=VALUE', ...] -> {field: value}, each checked against ScenarioConfig."""
    known = {f.name for f in dataclasses.fields(ScenarioConfig)}
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--set '{item}' must look like FIELD=VALUE")
        if name not in known:
            raise ValueError(f"--set: unknown scenario field '{name}' (hrl_mujoco/config.py "
                             f"lists them)")
        if name in out:
            raise ValueError(f"--set: '{name}' is given twice")
        out[name] = parse_value(name, text.strip())
    ScenarioConfig.from_overrides(**out)  # ranges and cross-field checks name the field
    return out
