"""What every report block module shares: the committed files a block reads (``Sources``), a
block's entry in a registry (``BlockSpec``), and the helpers of the blocks' prose.

A block module (``*_blocks.py``, beside the study whose figures it publishes) defines
``BLOCKS: dict[str, BlockSpec]``, NAME -> the files the block reads (paths relative to the
repository root) and the function that makes its text from them; hrl_mujoco/studies/report.py
merges the listed modules' registries. Numbers are formatted by hrl_mujoco.eval.doc_blocks
(``number``, ``span``, ``markdown_table``).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.eval.doc_blocks import number, span

# The vehicle models of the published tables, in their columns' order.
MODELS = ("mujoco", "single_track", "kinematic")


class Sources:
    """The committed files a block reads, by path relative to the root (JSON, read once)."""

    def __init__(self, root: Path) -> None:
        self.root, self._read = root, {}

    def _text(self, name: str) -> str:
        path = self.root / name
        if not path.is_file():
            raise UserError(f"report: {name} is missing (a block's source)")
        return path.read_text()

    def json(self, name: str) -> Any:
        if name not in self._read:
            self._read[name] = _nan_for_null(json.loads(self._text(name)))
        return self._read[name]

    def csv(self, name: str) -> list[dict[str, str]]:
        """A CSV file's rows as {column: text}."""
        if name not in self._read:
            self._read[name] = list(csv.DictReader(io.StringIO(self._text(name))))
        return self._read[name]


def _nan_for_null(value: Any) -> Any:
    """JSON's null back to NaN inside figure lists (the writers turned NaN into null)."""
    if isinstance(value, dict):
        return {k: _nan_for_null(v) for k, v in value.items()}
    if isinstance(value, list):
        return [math.nan if v is None else _nan_for_null(v) for v in value]
    return value


@dataclass(frozen=True)
class BlockSpec:
    """A block's entry: the files it reads and the function that makes its text from them."""

    sources: tuple[str, ...]
    make: Callable[[Sources], str]


def wrap(text: str, width: int = 96) -> str:
    """Prose in lines of at most ``width`` characters."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False))


def dash(values: list[float], decimals: int) -> str:
    """A range of values as "low-high" (one value alone)."""
    return span(values, decimals, joiner="-")


def meets(value: float | None, bound: float, at_least: bool = True) -> str:
    """A target's verdict: "met", "not met", or "not measured" where the value is missing."""
    if value is None or not math.isfinite(value):
        return "not measured"
    return "met" if (value >= bound if at_least else value <= bound) else "not met"


def made_by(src: Sources, name: str) -> str:
    """A sentence naming what made a benchmark file: the command, the code version, the
    libraries that decide its figures, the machine with its load at the start and end, and the
    wall time (its provenance record)."""
    record = src.json(name).get("provenance")
    if not record:
        return f"`{name}` holds no record of the command, code version or machine that made it."
    libs, machine = record["libraries"], record["machine"]
    load = machine.get("load_average_1min") or {}
    extra = "".join(f", {k} {libs[k]}" for k in ("torch", "highway-env")
                    if libs.get(k, "absent") != "absent")
    where = (f"1-minute load {number(load.get('start'), 1)} at the start and "
             f"{number(load.get('end'), 1)} at the end" if load else "load not recorded")
    return wrap(f"`{name}`: made by `{record['command']}` at {record['code_version']} "
                f"(MuJoCo {libs['mujoco']}, numpy {libs['numpy']}{extra}, Python "
                f"{libs['python']}) on {machine['cpu_count']} cores, {where}, in "
                f"{record['wall_seconds']:.0f} s.")
