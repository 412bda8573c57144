"""Generated blocks inside hand-written markdown: finding them, replacing them, comparing them.

A block is the text between a begin marker ``<!-- report: NAME from SOURCE[, SOURCE...] -->``
and the end marker ``<!-- /report -->``, each on a line of its own. ``hrl-mujoco report``
(hrl_mujoco/studies/report.py) writes each block's text from the result files it names; the
prose around the blocks is left as it is. Pure text functions: no files, no project imports.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

BEGIN = re.compile(r"^<!-- report: (?P<name>[a-z0-9][a-z0-9-]*) from (?P<sources>[^>]+?) -->$")
END = "<!-- /report -->"


class BlockError(ValueError):
    """A marker without its pair, or a block nested in another."""


@dataclass(frozen=True)
class Block:
    name: str
    sources: tuple[str, ...]
    begin: int  # index of the begin marker's line
    end: int  # index of the end marker's line
    body: tuple[str, ...]  # the lines between them


def begin_marker(name: str, sources: Sequence[str]) -> str:
    return f"<!-- report: {name} from {', '.join(sources)} -->"


def find_blocks(text: str, where: str = "") -> list[Block]:
    """Every block of a markdown text, in order (BlockError naming ``where`` and the line for
    an unpaired or nested marker)."""
    lines = text.split("\n")
    blocks, open_at = [], None
    for i, line in enumerate(lines):
        match = BEGIN.match(line.strip())
        if match:
            if open_at is not None:
                raise BlockError(f"{where}:{i + 1}: a report block begins inside another "
                                 f"(begun at line {open_at[0] + 1})")
            sources = tuple(s.strip() for s in match["sources"].split(","))
            open_at = (i, match["name"], sources)
        elif line.strip() == END:
            if open_at is None:
                raise BlockError(f"{where}:{i + 1}: '{END}' without a begin marker")
            begin, name, sources = open_at
            blocks.append(Block(name, sources, begin, i, tuple(lines[begin + 1:i])))
            open_at = None
        elif line.strip().startswith("<!-- report"):
            raise BlockError(f"{where}:{i + 1}: a report marker must read '<!-- report: NAME "
                             f"from SOURCE[, SOURCE] -->'")
    if open_at is not None:
        raise BlockError(f"{where}:{open_at[0] + 1}: report block '{open_at[1]}' has no "
                         f"'{END}'")
    return blocks


def replace_blocks(text: str, write: Callable[[Block], tuple[Sequence[str], str]]) -> str:
    """The text with each block's marker and body rewritten: ``write(block)`` gives (its
    sources, its body text)."""
    lines = text.split("\n")
    for block in reversed(find_blocks(text)):
        sources, body = write(block)
        lines[block.begin:block.end] = [begin_marker(block.name, sources),
                                        *body.rstrip("\n").split("\n")]
    return "\n".join(lines)


def first_difference(committed: str, generated: str) -> tuple[int, str, str] | None:
    """(1-based line, committed line, generated line) of the first difference, or None."""
    a, b = committed.split("\n"), generated.split("\n")
    for i in range(max(len(a), len(b))):
        x = a[i] if i < len(a) else "(no line)"
        y = b[i] if i < len(b) else "(no line)"
        if x != y:
            return i + 1, x, y
    return None


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A pipe table: the header, the rule, a line per row."""
    def line(cells: Sequence[Any]) -> str:
        return "|" + "".join(f" {c} |" if str(c) else " |" for c in cells)

    return "\n".join([line(header), "|" + " --- |" * len(header), *map(line, rows)])


def number(value: float | None, decimals: int) -> str:
    """A figure rounded to ``decimals`` ('n/a' for None or NaN)."""
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.{decimals}f}"


def span(values: Sequence[float], decimals: int, joiner: str = " to ", suffix: str = "") -> str:
    """'lo to hi' of some figures, each rounded ('x' once when they round alike)."""
    lo, hi = number(min(values), decimals), number(max(values), decimals)
    return f"{lo}{suffix}" if lo == hi else f"{lo}{suffix}{joiner}{hi}{suffix}"
