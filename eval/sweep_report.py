"""Sweep reports: csv, markdown and heatmaps of evaluation points over condition grids.

A point result is the dict that ``hrl_mujoco.studies.sweep`` keeps per (policy, condition
values): ``label`` (the policy), ``values`` (condition name -> value) and ``metrics``.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

PLOTTED = (("success_rate", "success %"), ("collision_rate", "collision %"),
           ("jerk_lat_rms", "lateral jerk RMS m/s³"))
CSV_METRICS = ("success_rate", "collision_rate", "lane_invasion_rate", "total_average_reward",
               "jerk_long_rms", "jerk_lat_rms", "accel_lat_p95", "comfort_fraction",
               "min_gap_m", "time_to_goal_s", "mean_episode_seconds")

Params = Sequence[tuple[str, Sequence[float]]]


def _num(value, decimals: int = 2) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{decimals}f}"


def sweep_csv(results: Sequence[Mapping[str, Any]], names: Sequence[str]) -> str:
    """One row per policy and point; a label with a comma in it (a randomized run's
    ``training seed 0, tyre_friction=0.4:1.0``) is quoted as CSV quotes it."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["policy", *names, *CSV_METRICS])
    for r in results:
        m = r["metrics"]
        writer.writerow([r["label"], *(repr(r["values"][n]) for n in names),
                         *("" if m.get(k) is None else repr(m[k]) for k in CSV_METRICS)])
    return text.getvalue()


def sweep_markdown(results: Sequence[Mapping[str, Any]], names: Sequence[str],
                   command: str) -> str:
    md = ["# Sweep\n", f"Command: `{command}`\n",
          f"{results[0]['metrics']['episodes']} seeded evaluation episodes per point.\n",
          "| Policy | " + " | ".join(names) + " | Success % | Collision % | Lane invasion % | "
          "Lat. jerk RMS | Comfort fraction |",
          "|" + " --- |" * (len(names) + 6)]
    for r in results:
        m = r["metrics"]
        md.append(f"| {r['label']} | " + " | ".join(f"{r['values'][n]:g}" for n in names)
                  + f" | {m['success_rate']:.1f} | {m['collision_rate']:.1f} | "
                  f"{m['lane_invasion_rate']:.1f} | {_num(m.get('jerk_lat_rms'))} | "
                  f"{_num(m.get('comfort_fraction'), 3)} |")
    return "\n".join(md) + "\n"


def metric_grid(results: Sequence[Mapping[str, Any]], params: Params, key: str) -> np.ndarray:
    """The metric over the first two parameters (rows: the second, columns: the first), each
    cell the mean over the points that share those two values (the further parameters)."""
    (n1, v1), (n2, v2) = params[0], params[1]
    total = np.zeros((len(v2), len(v1)))
    count = np.zeros((len(v2), len(v1)))
    for r in results:
        value = r["metrics"].get(key)
        if value is not None and math.isfinite(value):
            i, j = list(v2).index(r["values"][n2]), list(v1).index(r["values"][n1])
            total[i, j] += value
            count[i, j] += 1
    with np.errstate(invalid="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def heatmap_figures(results: Sequence[Mapping[str, Any]], params: Params) -> list[tuple[str, Any]]:
    """(metric key, figure) per plotted metric: one panel per policy, a heatmap over the first
    two parameters (a line plot when one parameter is swept)."""
    from hrl_mujoco.eval.pyplot import pyplot

    plt = pyplot()

    labels = list(dict.fromkeys(r["label"] for r in results))
    names = [n for n, _ in params]
    figures = []
    for key, title in PLOTTED:
        fig, axes = plt.subplots(1, len(labels), figsize=(3.6 * len(labels) + 1, 3.6),
                                 squeeze=False)
        for ax, label in zip(axes[0], labels):
            mine = [r for r in results if r["label"] == label]
            if len(params) == 1:
                xs = params[0][1]
                ys = [next(r["metrics"].get(key) for r in mine if r["values"][names[0]] == x)
                      for x in xs]
                ax.plot(xs, [np.nan if y is None else y for y in ys], "o-")
                ax.set_xlabel(names[0])
                ax.set_ylabel(title)
            else:
                (n1, v1), (n2, v2) = params[0], params[1]
                grid = metric_grid(mine, params, key)
                lo, hi = (0, 100) if key.endswith("rate") else (np.nanmin(grid), np.nanmax(grid))
                im = ax.imshow(grid, origin="lower", cmap="viridis", vmin=lo, vmax=hi,
                               aspect="auto")
                for i in range(len(v2)):
                    for j in range(len(v1)):
                        ax.text(j, i, _num(grid[i, j], 0 if key.endswith("rate") else 2),
                                ha="center", va="center", color="w", fontsize=9)
                ax.set_xticks(range(len(v1)), [f"{v:g}" for v in v1])
                ax.set_yticks(range(len(v2)), [f"{v:g}" for v in v2])
                ax.set_xlabel(n1)
                ax.set_ylabel(n2)
                fig.colorbar(im, ax=ax, shrink=0.8)
            ax.set_title(label, fontsize=9)
        fig.suptitle(title)
        fig.tight_layout()
        figures.append((key, fig))
    return figures
