"""The transfer matrix on the test files: agents trained on one vehicle model, each driven on all
three (replay traffic), as a table and a heatmap of the mean score and the goal count, and the
transfer's differences with intervals over the training seeds.

    python results/commonroad/learning/transfer_matrix.py --out results/commonroad/learning \
        mujoco=runs/learn/matrix_mujoco_s0,runs/learn/matrix_mujoco_s1,runs/learn/matrix_mujoco_s2 \
        single_track=runs/learn/matrix_single_track_s0 kinematic=runs/learn/matrix_kinematic_s0

Each argument is TRAINED_ON=FOLDER[,FOLDER...]: ``hrl-mujoco benchmark --checkpoint RUN
--dynamics mujoco,single_track,kinematic --traffic replay`` outputs on the test files, one
per training seed; a cell is the mean over the seeds, with the 95% bootstrap interval over them
(eval/statistics.py, as Table I's). The differences, each over the training seeds:

- on another model less on its own: each seed's mean score driven on the other model less the
  same seed's on the model it was trained on (paired by seed), bootstrapped over the seeds;
- against the MuJoCo-trained agents on MuJoCo: the reduced-model seeds' mean score on MuJoCo
  against the MuJoCo seeds' (two groups), by eval/statistics.py's ``judge`` (the bootstrap of
  the difference and Welch's test, "holds" where the reduced-model agents score higher).

And on which files: for the agents trained on a reduced model, each file whose ending on MuJoCo
differs from its ending on the model the agent was trained on, in any seed (the benchmark's own
fidelity.md in each run's folder says where and how the two models' paths part).
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hrl_mujoco.eval.statistics import bootstrap_ci, format_interval, judge

MODELS = ("mujoco", "single_track", "kinematic")
FIGURES = ("score", "goal", "at_fault", "comfortable")


def replay_rows(folder: str) -> list[dict[str, str]]:
    """A benchmark output's finished episodes with replay traffic."""
    with (Path(folder) / "records.csv").open() as f:
        return [r for r in csv.DictReader(f) if r["termination"] and r["traffic"] == "replay"]


def endings(folder: str) -> dict[str, dict[str, str]]:
    """Per evaluation model, each test file's ending (replay traffic), collisions with their
    kind and an at-fault mark."""
    rows = replay_rows(folder)
    out: dict[str, dict[str, str]] = defaultdict(dict)
    for r in rows:
        text = r["termination"]
        if text == "collision":
            fault = ", at fault" if r["at_fault"] == "True" else ""
            text = f"collision ({r['collision_kind'] or '?'}{fault})"
        out[r["dynamics"]][r["scenario_id"]] = text
    return out


def partings(specs: dict[str, list[str]]) -> list[str]:
    """The files whose ending on MuJoCo differs from the training model's in any seed of an
    agent trained on a reduced model: one line per file, each seed's two endings."""
    lines = []
    for trained, folders in specs.items():
        if trained == "mujoco" or trained not in MODELS:
            continue
        per_seed = [endings(folder) for folder in folders]
        files = sorted({f for e in per_seed for f in e.get(trained, {})
                        if f in e.get("mujoco", {}) and e["mujoco"][f] != e[trained][f]})
        for f in files:
            cells = [f"{e[trained].get(f, '-')} / {e['mujoco'].get(f, '-')}" for e in per_seed]
            lines.append(f"| {trained} | {f} | {'; '.join(cells)} |")
    if not lines:
        return []
    return ["", ("Files whose ending on MuJoCo differs from the training model's (seed by seed, "
            "on the training model / on MuJoCo):"), "",
            "| trained on | file | endings per seed |", "| --- | --- | --- |", *lines]


def seed_figures(folder: str) -> dict[str, dict[str, float]]:
    """Per evaluation model, one seed's figures on the test files with replay traffic: the mean
    score, the goal count, the at-fault count, the comfortable count (nuPlan's comfort term)
    and the file count. A model the folder holds no episode of is left out (not measured)."""
    rows = replay_rows(folder)
    figures = {}
    for model in MODELS:
        mine = [r for r in rows if r["dynamics"] == model]
        if mine:
            figures[model] = {
                "score": float(np.mean([float(r["score"]) for r in mine])),
                "goal": sum(r["termination"] == "goal" for r in mine),
                "at_fault": sum(r["at_fault"] == "True" for r in mine),
                "comfortable": sum(r["ego_is_comfortable"] == "1.0" for r in mine),
                "files": len(mine),
            }
    return figures


def cells(seeds: list[dict[str, dict[str, float]]]) -> dict[str, dict]:
    """Per evaluation model: each figure's seed values, mean and 95% interval over the seeds."""
    out = {}
    for model in MODELS:
        measured = [s[model] for s in seeds if model in s]
        if not measured:
            continue
        cell = {"seeds": len(measured), "files": measured[0]["files"]}
        for name in FIGURES:
            values = [float(s[name]) for s in measured]
            mean, lo, hi = bootstrap_ci(values)
            cell[name] = mean
            cell[f"{name}_interval"] = [lo, hi]
            cell[f"{name}_per_seed"] = values
        out[model] = cell
    return out


def differences(matrix: dict[str, dict], seeds: dict[str, list[dict]]) -> list[dict]:
    """The transfer's differences in mean score and in comfortable episodes (the module's
    docstring)."""
    rows = []
    for trained, per_seed in seeds.items():
        for other in MODELS:
            if other == trained or trained not in MODELS:
                continue
            both = [s for s in per_seed if other in s and trained in s]
            if both:
                rows.append({"trained_on": trained, "what": f"on {other} less on {trained}",
                             "seeds": len(both), **{
                                 key: list(bootstrap_ci([s[other][name] - s[trained][name]
                                                         for s in both]))
                                 for key, name in (("difference", "score"),
                                                   ("comfortable_difference", "comfortable"))}})
    base = matrix.get("mujoco", {}).get("mujoco")
    for trained, row in matrix.items():
        cell = row.get("mujoco")
        if trained == "mujoco" or cell is None or base is None:
            continue
        j = judge(cell["score_per_seed"], base["score_per_seed"])
        comfortable = judge(cell["comfortable_per_seed"], base["comfortable_per_seed"])
        rows.append({"trained_on": trained, "what": "on mujoco less the mujoco-trained on mujoco",
                     "seeds": cell["seeds"], "difference": list(j.difference),
                     "comfortable_difference": list(comfortable.difference),
                     "verdict": j.verdict, "welch_p": j.welch_p})
    return rows


def heatmap(matrix: dict[str, dict], path: Path) -> None:
    trained = [m for m in MODELS if m in matrix]
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 3.8), dpi=120)
    for ax, key, title in ((axes[0], "score", "mean score"), (axes[1], "goal", "goals")):
        grid = np.array([[matrix[t][e][key] if e in matrix[t] else np.nan for e in MODELS]
                         for t in trained])
        image = ax.imshow(grid, cmap="viridis")
        for i in range(len(trained)):
            for j in range(len(MODELS)):
                missing = bool(np.isnan(grid[i, j]))
                ax.text(j, i, "not\nmeasured" if missing else f"{grid[i, j]:.1f}",
                        ha="center", va="center", color="k" if missing else "w",
                        fontsize=8 if missing else None)
        ax.set_xticks(range(len(MODELS)), MODELS)
        counts = [max(int(c["seeds"]) for c in matrix[t].values()) for t in trained]
        ax.set_yticks(range(len(trained)), [f"{t} ({n} seed{'s' if n > 1 else ''})"
                                            for t, n in zip(trained, counts, strict=True)])
        ax.set_xlabel("evaluated on")
        if ax is axes[0]:
            ax.set_ylabel("trained on")
        files = int(next(iter(matrix[trained[0]].values()))["files"])
        ax.set_title(f"{title}, {files} test files, replay (mean over seeds)")
        fig.colorbar(image, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path)


def table(matrix: dict[str, dict], diffs: list[dict]) -> list[str]:
    lines = [("| trained on | evaluated on | seeds | goal | at-fault collisions | comfortable | "
             "mean score [95% interval over seeds] |"),
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in (m for m in MODELS if m in matrix):
        for e in MODELS:
            c = matrix[t].get(e)
            if c is None:
                lines.append(f"| {t} | {e} | - | not measured | - | - | - |")
                continue
            interval = (c["score"], *c["score_interval"])
            lines.append(f"| {t} | {e} | {c['seeds']} | {c['goal']:.1f} of {c['files']:.0f} | "
                         f"{c['at_fault']:.1f} | {c['comfortable']:.1f} | "
                         f"{format_interval(interval, 1)} |")
    if diffs:
        lines += ["", ("| trained on | difference | seeds | mean score [95% interval] | "
                       "verdict (Welch's p) | comfortable episodes [95% interval] |"),
                  "| --- | --- | --- | --- | --- | --- |"]
        for d in diffs:
            verdict = (f"{d['verdict']} ({d['welch_p']:.3g})" if "verdict" in d
                       and np.isfinite(d["welch_p"]) else d.get("verdict", "-"))
            lines.append(f"| {d['trained_on']} | {d['what']} | {d['seeds']} | "
                         f"{_signed(d['difference'], d['seeds'])} | {verdict} | "
                         f"{_signed(d['comfortable_difference'], d['seeds'])} |")
    return lines


def _signed(difference: list[float], seeds: int) -> str:
    mean, lo, hi = difference
    if seeds > 1 and np.isfinite(lo) and np.isfinite(hi):
        return f"{mean:+.1f} [{lo:+.1f}, {hi:+.1f}]"
    return f"{mean:+.1f} (no interval)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="TRAINED_ON=FOLDER[,FOLDER...]")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    specs = {}
    for spec in a.runs:
        trained, folders = spec.split("=", 1)
        specs[trained] = folders.split(",")
    seeds = {trained: [seed_figures(f) for f in folders] for trained, folders in specs.items()}
    matrix = {trained: cells(per_seed) for trained, per_seed in seeds.items()}
    diffs = differences(matrix, seeds)
    out = Path(a.out)
    (out / "transfer_matrix.json").write_text(
        json.dumps({"cells": matrix, "differences": diffs}, indent=2) + "\n")
    heatmap(matrix, out / "transfer_matrix.png")
    lines = table(matrix, diffs) + partings(specs)
    (out / "transfer_matrix.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
