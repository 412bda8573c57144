"""The training runs' goal rate against episodes (a rolling mean over 100 episodes), one line per
seed, beside the rule's and the planner's goal rate on the train part (MuJoCo, replay). Where a
run folder holds validation.csv (``train --validate-every K``), its validation goal rate joins
the same axes (dotted, the seed's colour) and a second panel gives its mean planning score,
both against the episodes trained.

    python results/commonroad/learning/plot_curves.py results/commonroad/learning [PREFIX]

The runs are the folder's ``PREFIX*`` folders (default ``seed_``); with another prefix the
figure is ``learning_curves_PREFIX.png`` (``single_track_seed_`` gives
``learning_curves_single_track_seed.png``). The title names the runs' method and vehicle model
(their config.json).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hrl_mujoco.envs.commonroad.split import scenario_name

WINDOW = 100  # episodes
BASELINES = {"pdm-planner": "results/commonroad/benchmark/real_pdm_planner/records.csv",
             "commonroad-rule": "results/commonroad/benchmark/real/records.csv"}


def _train_rate(path: str, train: set[str]) -> float:
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if r["dynamics"] == "mujoco"
                and r["traffic"] == "replay" and scenario_name(Path(r["file"]).name) in train]
    return 100.0 * sum(r["termination"] == "goal" for r in rows) / len(rows)


def _validation(seed_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A run's validation.csv as (episodes, goal rate [%], mean score), or None without it."""
    path = seed_dir / "validation.csv"
    if not path.exists():
        return None
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return (np.array([int(r["episode"]) for r in rows]),
            np.array([100.0 * int(r["goals"]) / int(r["files"]) for r in rows]),
            np.array([float(r["mean_score"]) for r in rows]))


MODEL_NAMES = {"mujoco": "MuJoCo", "single_track": "single-track", "kinematic": "kinematic"}


def main(folder: str, prefix: str = "seed_") -> int:
    out = Path(folder)
    seed_dirs = sorted(out.glob(f"{prefix}*"))
    if not seed_dirs:
        print(f"plot_curves: no {prefix}* folder in {folder}: give a folder of training runs",
              file=sys.stderr)
        return 2
    first = json.loads((seed_dirs[0] / "config.json").read_text())
    model = first["env_overrides"].get("dynamics", "mujoco")
    validations = {d: _validation(d) for d in seed_dirs}
    validated = any(v is not None for v in validations.values())
    if validated:
        fig, (ax, ax_score) = plt.subplots(1, 2, figsize=(13.0, 4.0), dpi=120)
    else:
        fig, ax = plt.subplots(figsize=(9.5, 4.0), dpi=120)
    train: set[str] = set()
    for seed_dir in seed_dirs:
        with (seed_dir / "progress.csv").open() as f:
            goal = np.array([r["termination"] == "goal" for r in csv.DictReader(f)], float)
        rolling = np.convolve(goal, np.ones(WINDOW) / WINDOW, mode="valid") * 100.0
        line, = ax.plot(np.arange(WINDOW, len(goal) + 1), rolling,
                        label=f"agent, {seed_dir.name}")
        v = validations[seed_dir]
        if v is not None:
            episodes, goal_rate, score = v
            ax.plot(episodes, goal_rate, ":o", ms=3, color=line.get_color(),
                    label=f"greedy on the validation part, {seed_dir.name}")
            ax_score.plot(episodes, score, "-o", ms=3, color=line.get_color(),
                          label=seed_dir.name)
        config = json.loads((seed_dir / "config.json").read_text())
        train = {scenario_name(n) for n in config["split"]["files"]["train"]}
    for label, path in BASELINES.items():
        where = "" if model == "mujoco" else " on MuJoCo"
        ax.axhline(_train_rate(path, train), ls="--", color="k" if label == "pdm-planner"
                   else "grey", label=f"{label}, each train file once{where}")
    ax.set_xlabel("training episode")
    ax.set_ylabel(f"goal rate [%] (training: last {WINDOW} episodes)" if validated
                  else f"goal rate over the last {WINDOW} episodes [%]")
    ax.set_title(f"{first['method']['name']} on the train part ({MODEL_NAMES[model]}, replay "
                 "traffic)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    if validated:
        ax_score.set_xlabel("training episode")
        ax_score.set_ylabel("mean planning score (docs/scoring.md)")
        ax_score.set_title("greedy policy, each validation file once")
        ax_score.legend(fontsize=8)
        ax_score.grid(alpha=0.3)
    fig.tight_layout()
    name = "learning_curves.png" if prefix == "seed_" else f"learning_curves_{prefix.rstrip('_')}.png"
    fig.savefig(out / name)
    print(f"wrote {out / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
