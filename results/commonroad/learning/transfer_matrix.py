"""The transfer matrix on the test files: agents trained on one vehicle model, each driven on all
three (replay traffic), as a table and a heatmap of the mean score and the goal count.

    python results/commonroad/learning/transfer_matrix.py --out results/commonroad/learning \
        mujoco=runs/learn/matrix_mujoco_s0,runs/learn/matrix_mujoco_s1,runs/learn/matrix_mujoco_s2 \
        single_track=runs/learn/matrix_single_track_s0 kinematic=runs/learn/matrix_kinematic_s0

Each argument is TRAINED_ON=FOLDER[,FOLDER...]: ``hrl-mujoco benchmark --checkpoint RUN
--dynamics mujoco,single_track,kinematic --traffic replay`` outputs on the test files, one
per training seed; a cell is the mean over the seeds.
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

MODELS = ("mujoco", "single_track", "kinematic")


def cells(folders: list[str]) -> dict[str, dict[str, float]]:
    """Per evaluation model: the mean over the folders (seeds) of the mean score, the goal
    count and the at-fault count."""
    per = defaultdict(lambda: defaultdict(list))
    for folder in folders:
        with (Path(folder) / "records.csv").open() as f:
            rows = [r for r in csv.DictReader(f) if r["termination"] and r["traffic"] == "replay"]
        for model in MODELS:
            mine = [r for r in rows if r["dynamics"] == model]
            if not mine:  # a cell not measured (the folder holds no episode on that model)
                continue
            per[model]["score"].append(float(np.mean([float(r["score"]) for r in mine])))
            per[model]["goal"].append(sum(r["termination"] == "goal" for r in mine))
            per[model]["at_fault"].append(sum(r["at_fault"] == "True" for r in mine))
            per[model]["files"].append(len(mine))
    return {m: {k: float(np.mean(v)) for k, v in d.items()} | {"seeds": len(d["score"])}
            for m, d in per.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="TRAINED_ON=FOLDER[,FOLDER...]")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    matrix = {}
    for spec in a.runs:
        trained, folders = spec.split("=", 1)
        matrix[trained] = cells(folders.split(","))
    out = Path(a.out)
    (out / "transfer_matrix.json").write_text(json.dumps(matrix, indent=2) + "\n")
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
        seeds = [max(int(c["seeds"]) for c in matrix[t].values()) for t in trained]
        ax.set_yticks(range(len(trained)), [f"{t} ({n} seed{'s' if n > 1 else ''})"
                                            for t, n in zip(trained, seeds, strict=True)])
        ax.set_xlabel("evaluated on")
        if ax is axes[0]:
            ax.set_ylabel("trained on")
        files = int(next(iter(matrix[trained[0]].values()))["files"])
        ax.set_title(f"{title}, {files} test files, replay")
        fig.colorbar(image, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(out / "transfer_matrix.png")
    lines = ["| trained on | evaluated on | seeds | goal | at-fault collisions | mean score |",
             "| --- | --- | --- | --- | --- | --- |"]
    for t in trained:
        for e in MODELS:
            c = matrix[t].get(e)
            if c is None:
                lines.append(f"| {t} | {e} | - | not measured | - | - |")
                continue
            lines.append(f"| {t} | {e} | {c['seeds']} | {c['goal']:.1f} of {c['files']:.0f} | "
                         f"{c['at_fault']:.1f} | {c['score']:.1f} |")
    (out / "transfer_matrix.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
