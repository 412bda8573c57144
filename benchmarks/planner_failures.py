"""What a benchmark run's method still fails on, file by file (not a timing: it reads records).

    python benchmarks/planner_failures.py results/commonroad/benchmark/real_pdm_planner/records.csv \
        [--dynamics mujoco] --out results/commonroad/benchmark/real_pdm_planner/failures.md

For each traffic mode of the model: the counts by ending and kind (a collision's kind and
whether it is at fault: docs/scoring.md), and every file that does not reach the goal with its
ending, kind and time, grouped by scenario family.
"""

from __future__ import annotations

import argparse
import csv
from collections import Counter, defaultdict
from pathlib import Path


def kind(row: dict) -> str:
    """The ending with, for a collision, its kind and fault."""
    if row["termination"] != "collision":
        return row["termination"]
    fault = "at fault" if row["at_fault"] == "True" else "not at fault"
    return f"collision ({row['collision_kind']}, {fault})"


def _at(row: dict) -> str:
    return f" at {float(row['time_s']):.1f} s" if row.get("time_s") else ""


def failures(rows: list[dict], dynamics: str) -> str:
    out = []
    for traffic in sorted({r["traffic"] for r in rows}):
        mine = [r for r in rows if r["dynamics"] == dynamics and r["traffic"] == traffic
                and r["termination"]]  # a skipped file's row has no ending
        failed = [r for r in mine if r["termination"] != "goal"]
        out.append(f"## {dynamics}, {traffic} traffic: {len(failed)} of {len(mine)} files "
                   "without the goal\n")
        out.append("| ending | files |\n| --- | ---: |")
        out += [f"| {k} | {n} |" for k, n in Counter(kind(r) for r in failed).most_common()]
        by_family = defaultdict(list)
        for r in failed:
            by_family[r["family"]].append(r)
        out.append("")
        for family in sorted(by_family):
            items = ", ".join(f"{r['scenario_id']} {kind(r)}{_at(r)}"
                              for r in sorted(by_family[family], key=lambda r: r["scenario_id"]))
            out.append(f"- {family}: {items}")
        out.append("")
    return "\n".join(out)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", help="a benchmark run's records.csv")
    parser.add_argument("--dynamics", default="mujoco")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    with open(a.records) as f:
        rows = list(csv.DictReader(f))
    text = (f"# Files without the goal ({Path(a.records).parent.name})\n\n"
            + failures(rows, a.dynamics))
    Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
