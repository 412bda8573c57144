"""A seeded split of a folder's CommonRoad scenario files into train, validation and test parts,
by file (never by episode: every episode of a file lies in the file's part).

The rule: a file's part depends on its name and the split's seed alone. With ``name`` the file
name less its .xml or .xml.gz suffix (so NAME.xml and NAME.xml.gz fall in the same part), u is
the first 8 bytes of SHA-256 of ``"{seed}:{name}"`` read as a big-endian number over 2^64, in
[0, 1); the file is in train where u < f_train, in validation where u < f_train +
f_validation, else in test. Adding files to a folder or taking some away moves no other file
between parts; the parts' sizes follow the fractions on average (each file falls by itself,
so a part of n files holds about n f +- sqrt(n f (1 - f)) of them).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrl_mujoco.envs.commonroad.names import SCENARIO_SUFFIXES, is_scenario_name

PARTS = ("train", "validation", "test")
DEFAULT_FRACTIONS = (0.70, 0.15, 0.15)
DEFAULT_SEED = 0


def scenario_name(file_name: str) -> str:
    """A scenario file's name less its .xml / .xml.gz suffix."""
    lower = file_name.lower()
    for suffix in sorted(SCENARIO_SUFFIXES, key=len, reverse=True):
        if lower.endswith(suffix):
            return file_name[:-len(suffix)]
    return file_name


def hash_fraction(name: str, seed: int) -> float:
    """u in [0, 1) of the module docstring's rule for a scenario ``name`` and a split seed."""
    digest = hashlib.sha256(f"{seed}:{name}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0 ** 64


def part_of(file_name: str, seed: int = DEFAULT_SEED,
            fractions: tuple[float, float, float] = DEFAULT_FRACTIONS) -> str:
    """The part ('train', 'validation' or 'test') of a scenario file of name ``file_name``."""
    u = hash_fraction(scenario_name(file_name), seed)
    if u < fractions[0]:
        return PARTS[0]
    if u < fractions[0] + fractions[1]:
        return PARTS[1]
    return PARTS[2]


def check_fractions(fractions: Any) -> tuple[float, float, float]:
    """Three finite fractions >= 0 (train, validation, test) summing to 1; ValueError
    naming the problem otherwise."""
    try:
        values = tuple(float(f) for f in fractions)
    except (TypeError, ValueError):
        raise ValueError("split fractions must be three numbers (train, validation, test)"
                         ) from None
    if len(values) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise ValueError("split fractions must be three numbers >= 0 (train, validation, "
                         "test)")
    if abs(sum(values) - 1.0) > 1e-6:
        raise ValueError(f"split fractions {', '.join(f'{v:g}' for v in values)} sum to "
                         f"{sum(values):g}, not 1")
    return values  # type: ignore[return-value]


@dataclass(frozen=True)
class Split:
    """A folder's scenario files split into parts: the rule's seed and fractions, and each
    part's file names (sorted)."""

    folder: Path
    seed: int
    fractions: tuple[float, float, float]
    parts: dict[str, list[str]]

    def files(self, part: str) -> list[Path]:
        """The files of ``part``; ValueError for a name that is not a part."""
        if part not in PARTS:
            raise ValueError(f"split part {part!r} is not one of {', '.join(PARTS)}")
        return [self.folder / name for name in self.parts[part]]

    def record(self, part: str | None = None) -> dict[str, Any]:
        """The split as a run records it: the rule, the folder, the part used (if any) and
        every part's files."""
        return {"rule": "sha256(seed:name) over 2^64 against the cumulative fractions "
                        "(hrl_mujoco/envs/commonroad/split.py)",
                "folder": str(self.folder), "seed": self.seed,
                "fractions": dict(zip(PARTS, self.fractions)), "part": part,
                "files": {p: list(self.parts[p]) for p in PARTS}}


def split_folder(folder: str | Path, seed: int = DEFAULT_SEED,
                 fractions: Any = DEFAULT_FRACTIONS) -> Split:
    """The split of ``folder``'s .xml / .xml.gz files; ValueError (one line) for a path that
    is not a folder, a folder without scenario files, bad fractions, or a split that leaves
    a part empty."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"a split needs a folder of scenario files; {folder} is not a folder")
    fractions = check_fractions(fractions)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"the split seed must be an integer, got {seed!r}")
    names = sorted(f.name for f in folder.iterdir() if f.is_file() and is_scenario_name(f.name))
    if not names:
        raise ValueError(f"scenario folder {folder}: no .xml or .xml.gz files to split")
    parts: dict[str, list[str]] = {p: [] for p in PARTS}
    for name in names:
        parts[part_of(name, seed, fractions)].append(name)
    empty = [p for p in PARTS if not parts[p]]
    if empty:
        shown = ", ".join(f"{p} {len(parts[p])}" for p in PARTS)
        raise ValueError(f"the split of {folder}'s {len(names)} files (seed {seed}, fractions "
                         f"{', '.join(f'{f:g}' for f in fractions)}) leaves "
                         f"{' and '.join(empty)} empty ({shown} files): give "
                         f"{'it a larger fraction' if len(empty) == 1 else 'them larger fractions'}"
                         f", another split seed (--split-seed), or more files")
    return Split(folder, seed, fractions, parts)
