"""The published figures of the agents trained on the committed set's train part and judged on
its test part (results/commonroad/learning/: test_table.py's summary.json; the training
benchmark's file, benchmarks/scenario_train_bench.py), in README.md and docs/performance.md.
"""

from __future__ import annotations

import math

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.eval.statistics import format_interval
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, wrap

TEST_TABLE = "results/commonroad/learning/summary.json"
TRAIN_BENCH = "benchmarks/results/scenario_train_bench.json"
BASELINES = ("pdm-planner", "commonroad-rule")


def _with_interval(entry: dict, name: str) -> str:
    lo, hi = entry[f"{name}_interval"]
    return format_interval((entry[name], lo, hi), 1)


def learning_headline(src: Sources) -> str:
    """README.md: on the test files, MuJoCo, per traffic mode: each trained agent (the mean
    over its training seeds with the 95% bootstrap interval over them), the planner and the
    rule; then each agent's mean score against the planner's, and one agent's against
    another's where the table pairs them, by both of Table I's tests."""
    summary = src.json(TEST_TABLE)
    rows = []
    for traffic in ("replay", "reactive"):
        key = f"mujoco/{traffic}"
        for label, by in summary["methods"].items():
            entry = by.get(key)
            if entry is None:
                continue
            if "seeds" in entry:
                seeds = f"{entry['seeds']} seed{'s' if entry['seeds'] > 1 else ''}"
                rows.append([f"{label} ({seeds})", f"MuJoCo, {traffic}",
                             str(entry["files"]), _with_interval(entry, "goal"),
                             f"{entry['at_fault']:.1f}", _with_interval(entry, "mean_score")])
            else:
                rows.append([label, f"MuJoCo, {traffic}", str(entry["files"]),
                             str(entry["goal"]), str(entry["at_fault"]),
                             f"{entry['mean_score']:.1f}"])
    verdicts = []
    for label, by in summary["against_planner"].items():
        for key, c in by.items():
            mean, lo, hi = c["difference"]
            if not (math.isfinite(lo) and math.isfinite(hi)):
                continue  # a single seed: no interval, no test
            verdicts.append(f"{label} on {key.replace('/', ', ')}: {mean:+.1f} "
                            f"[{lo:+.1f}, {hi:+.1f}] points against the planner (Welch's p "
                            f"{c['welch_p']:.3g}); within 5 points or above: "
                            f"{c['within_target_gap']}.")
    for pair, by in summary.get("versus", {}).items():
        first, _, second = pair.partition("|")
        for key, c in by.items():
            mean, lo, hi = c["difference"]
            if math.isfinite(lo) and math.isfinite(hi):
                verdicts.append(f"{first} against {second} on {key.replace('/', ', ')}: "
                                f"{mean:+.1f} [{lo:+.1f}, {hi:+.1f}] (Welch's p "
                                f"{c['welch_p']:.3g}); the first scores higher: {c['verdict']}.")
    return (markdown_table(["method", "model, traffic", "test files", "goal",
                            "at-fault collisions", "mean score"], rows)
            + "\n\n" + wrap(" ".join(verdicts)) + "\n\n" + made_by(src, TEST_TABLE))


def scenario_train_bench(src: Sources) -> str:
    """docs/performance.md: a training run on the set's train part and where its time goes."""
    run = src.json(TRAIN_BENCH)
    args = run["train_args"]
    rows = [["training files", str(run["files"])],
            ["episodes (warm start)", f"{run['episodes']} ({args['warmup_episodes']})"],
            ["actions, method", f"{args['actions']}, {args['method']}"],
            ["env steps, simulated time", f"{run['env_steps']}, {run['sim_seconds']:.0f} s"],
            ["wall time", f"{run['wall_seconds']:.0f} s (target {run['target_seconds']:.0f} s)"],
            ["setup: reading and building the files' scenes", f"{run['setup_seconds']:.0f} s"],
            ["episodes (physics, tracker, traffic, policy, warm start's planner)",
             f"{run['env_seconds']:.0f} s"],
            ["gradient updates after the episodes", (f"{run['update_seconds']:.0f} s "
                                                    f"({run['updates']} updates)")],
            ["DQfD pre-training", f"{run['pretrain_seconds']:.0f} s"],
            ["peak RSS", f"{run['peak_rss_mib']:.0f} MiB"]]
    return markdown_table(["what", "figure"], rows) + "\n\n" + made_by(src, TRAIN_BENCH)


BLOCKS: dict[str, BlockSpec] = {
    "learning-headline": BlockSpec((TEST_TABLE,), learning_headline),
    "scenario-train-bench": BlockSpec((TRAIN_BENCH,), scenario_train_bench),
}
