"""The agents trained on the set's train part, judged on its test part beside the planner and the
rule on the same files (README.md in this folder has the commands).

    python results/commonroad/learning/test_table.py --agent LABEL=DIR,DIR,DIR ... \
        --planner results/commonroad/benchmark/real_pdm_planner/records.csv \
        --rule results/commonroad/benchmark/real/records.csv --out results/commonroad/learning

Each DIR of an ``--agent`` (repeatable: one per trained agent) is a ``hrl-mujoco benchmark
--checkpoint RUN`` output on the test files (its records.csv, one training seed). Per method,
model and traffic mode: files, goal, at-fault collisions and the mean score; for the agents
the mean over seeds with a 95% bootstrap interval over the seeds (eval/statistics.py's
bootstrap_ci, as Table I's). ``comparison.md``: each agent's mean score against the
planner's, by both of Table I's tests (eval/statistics.py's judge: the bootstrap interval of the difference and
Welch's t-test on the seeds' means; the planner is deterministic on these files, so its value
stands for every seed). ``--versus "A|B"`` (repeatable) adds agent A against agent B to
comparison.md by the same two tests, each side's seeds resampled within themselves (the
paper's question of one method against another, Table I's second test).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.commonroad.split import scenario_name
from hrl_mujoco.eval.statistics import bootstrap_ci, format_interval, judge

TARGET_GAP = 5.0  # points: the agent's mean score within this of the planner's (the target)


def _rows(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def _figures(rows: list[dict]) -> dict:
    n = len(rows)
    return {"files": n,
            "goal": sum(r["termination"] == "goal" for r in rows),
            "at_fault": sum(r["at_fault"] == "True" for r in rows),
            "mean_score": float(np.mean([float(r["score"]) for r in rows])) if n else None}


def _agent_figures(seeds: list[list[dict]]) -> dict[str, dict]:
    """Per model and traffic mode: the seeds' figures, their means and intervals."""
    per_seed = defaultdict(list)
    for rows in seeds:
        by = defaultdict(list)
        for r in rows:
            by[f"{r['dynamics']}/{r['traffic']}"].append(r)
        for k, v in by.items():
            per_seed[k].append(_figures(v))
    agent = {}
    for k, figures in sorted(per_seed.items()):
        entry = {"seeds": len(figures), "files": figures[0]["files"], "per_seed": figures}
        for name in ("goal", "at_fault", "mean_score"):
            values = [f[name] for f in figures]
            entry[name] = float(np.mean(values))
            entry[f"{name}_interval"] = list(bootstrap_ci(values)[1:])
        agent[k] = entry
    return agent


def _comparison(groups: dict[str, dict], agents: list[str]) -> dict[str, dict]:
    """Each agent's mean score against the planner's, per model and traffic mode."""
    out: dict[str, dict] = {}
    for label in agents:
        for k, entry in groups[label].items():
            planner = groups["pdm-planner"].get(k)
            if planner is None:
                continue
            mine = [f["mean_score"] for f in entry["per_seed"]]
            if len(mine) < 2:
                continue  # one training seed: no interval over seeds, no test
            theirs = [planner["mean_score"]] * len(mine)
            j = judge(mine, theirs)
            near = judge([m + TARGET_GAP for m in mine], theirs)
            out.setdefault(label, {})[k] = {"difference": list(j.difference),
                                            "welch_p": j.welch_p, "verdict": j.verdict,
                                            "within_target_gap": near.verdict}
    return out


def _versus(groups: dict[str, dict], pairs: list[tuple[str, str]]) -> dict[str, dict]:
    """Agent A's mean score against agent B's, per model and traffic mode both were run on."""
    out: dict[str, dict] = {}
    for a, b in pairs:
        for k, entry in groups[a].items():
            other = groups[b].get(k)
            if other is None:
                continue
            mine = [f["mean_score"] for f in entry["per_seed"]]
            theirs = [f["mean_score"] for f in other["per_seed"]]
            j = judge(mine, theirs)
            out.setdefault(f"{a}|{b}", {})[k] = {"difference": list(j.difference),
                                                 "welch_p": j.welch_p, "verdict": j.verdict}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", action="append", required=True,
                        help="LABEL=DIR,DIR,...: an agent's benchmark output folders, one per "
                             "training seed (repeatable)")
    parser.add_argument("--planner", required=True)
    parser.add_argument("--rule", required=True)
    parser.add_argument("--versus", action="append", default=[],
                        help='"A|B": agent A against agent B by the same tests (repeatable)')
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    agents = {}
    for spec in a.agent:
        label, _, dirs = spec.partition("=")
        agents[label] = [_rows(Path(d) / "records.csv") for d in dirs.split(",")]
    test = {scenario_name(Path(r["file"]).name) for r in next(iter(agents.values()))[0]}
    groups: dict[str, dict] = {}
    for label, path in (("pdm-planner", a.planner), ("commonroad-rule", a.rule)):
        by = defaultdict(list)
        for r in _rows(Path(path)):
            if scenario_name(Path(r["file"]).name) in test:
                by[f"{r['dynamics']}/{r['traffic']}"].append(r)
        groups[label] = {k: _figures(v) for k, v in sorted(by.items())}
    for label, seeds in agents.items():
        groups[label] = _agent_figures(seeds)
    comparison = _comparison(groups, list(agents))
    pairs = []
    for spec in a.versus:
        first, _, second = spec.partition("|")
        missing = [x for x in (first, second) if x not in agents]
        if missing:
            parser.error(f"--versus {spec!r}: no --agent labelled {missing[0]!r}")
        pairs.append((first, second))
    versus = _versus(groups, pairs)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(
        {"test_files": sorted(test), "methods": groups, "against_planner": comparison,
         "versus": versus, "provenance": provenance()},
        indent=2) + "\n")
    rows = [("| agent | model, traffic | agent - planner, mean score [95% interval] | "
            "Welch's p | the agent scores higher | within 5 points or above |"),
            "| --- | --- | --- | --- | --- | --- |"]
    for label, by in comparison.items():
        for k, c in by.items():
            rows.append(f"| {label} | {k.replace('/', ', ')} | "
                        f"{format_interval(tuple(c['difference']), 1)} | {c['welch_p']:.3g} | "
                        f"{c['verdict']} | {c['within_target_gap']} |")
    if versus:
        rows += ["", ("| agent A | agent B | model, traffic | A - B, mean score [95% interval] | "
                      "Welch's p | A scores higher |"), "| --- | --- | --- | --- | --- | --- |"]
        for pair, by in versus.items():
            first, _, second = pair.partition("|")
            for k, c in by.items():
                rows.append(f"| {first} | {second} | {k.replace('/', ', ')} | "
                            f"{format_interval(tuple(c['difference']), 1)} | "
                            f"{c['welch_p']:.3g} | {c['verdict']} |")
    (out / "comparison.md").write_text("\n".join(rows) + "\n")
    lines = ["| method | model, traffic | files | goal | at-fault collisions | mean score |",
             "| --- | --- | --- | --- | --- | --- |"]
    for label, by in groups.items():
        for k, f in by.items():
            if "seeds" in f:
                goal = format_interval((f["goal"], *f["goal_interval"]), 1)
                score = format_interval((f["mean_score"], *f["mean_score_interval"]), 1)
                seeds = f"{f['seeds']} seed{'s' if f['seeds'] > 1 else ''}"
                lines.append(f"| {label} ({seeds}) | {k.replace('/', ', ')} | {f['files']} | "
                             f"{goal} | {f['at_fault']:.1f} | {score} |")
            else:
                lines.append(f"| {label} | {k.replace('/', ', ')} | {f['files']} | {f['goal']} | "
                             f"{f['at_fault']} | {f['mean_score']:.1f} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
