"""What an agent still fails on, file by file: every test file where a training seed of the
agent misses the goal or the planner does, with each seed's ending and the planner's.

    python results/commonroad/learning/failures.py --agent LABEL=DIR,DIR,... \
        --planner results/commonroad/benchmark/real_pdm_planner/records.csv \
        --dynamics mujoco --traffic replay --out results/commonroad/learning/failures.md

Each DIR is a ``hrl-mujoco benchmark --checkpoint RUN`` output on the test files (its
records.csv, one training seed); ``--agent`` may be repeated (one section each). An ending is
the record's termination, with the collision's kind and "at fault" where the scoring found the
ego at fault.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path


def _records(path: Path, dynamics: str, traffic: str) -> dict[str, dict]:
    with path.open() as f:
        return {r["scenario_id"]: r for r in csv.DictReader(f)
                if r["dynamics"] == dynamics and r["traffic"] == traffic and r["termination"]}


def ending(r: dict | None) -> str:
    """A record's ending in words: ``goal``, ``collision (side, at fault)``, ``timeout``."""
    if r is None:
        return "-"
    if r["termination"] != "collision":
        return r["termination"]
    kind = r.get("collision_kind") or "?"
    return f"collision ({kind}{', at fault' if r['at_fault'] == 'True' else ''})"


def section(label: str, folders: list[str], planner: dict[str, dict], dynamics: str,
            traffic: str) -> list[str]:
    seeds = [_records(Path(f) / "records.csv", dynamics, traffic) for f in folders]
    files = sorted(set().union(*seeds))
    numbers = ", ".join(str(k) for k in range(len(folders)))
    lines = [f"## {label}: {dynamics}, {traffic} traffic ({len(folders)} seeds)", "",
             f"| file | the agent (seeds {numbers}) | the planner |", "| --- | --- | --- |"]
    for name in files:
        ends = [ending(s.get(name)) for s in seeds]
        theirs = ending(planner.get(name))
        if all(e == "goal" for e in ends) and theirs == "goal":
            continue
        shown = (f"{ends[0]} in every seed" if len(set(ends)) == 1 and len(ends) > 1
                 else "; ".join(ends))
        lines.append(f"| {name} | {shown} | {theirs} |")
    missed = sum(e != "goal" for s in seeds for e in map(ending, s.values()))
    at_fault = sum(r["at_fault"] == "True" for s in seeds for r in s.values())
    lines += ["", f"Over the seeds: {missed} endings without the goal, {at_fault} at fault.", ""]
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", action="append", required=True, help="LABEL=DIR[,DIR...]")
    parser.add_argument("--planner", required=True)
    parser.add_argument("--dynamics", default="mujoco")
    parser.add_argument("--traffic", default="replay")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    planner = _records(Path(a.planner), a.dynamics, a.traffic)
    lines = ["# What the agents still fail on, test file by test file", "",
             "Made by results/commonroad/learning/failures.py (its docstring has the command).",
             ""]
    for spec in a.agent:
        label, folders = spec.split("=", 1)
        lines += section(label, folders.split(","), planner, a.dynamics, a.traffic)
    Path(a.out).write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
