"""``hrl-mujoco sweep``: every policy over every combination of physics and sensing conditions.

A point is (policy, condition values); each is evaluated on the same seeded episodes, in
parallel on the table runner (local pool or Ray), kept as ``points/<name>.json`` and skipped on a
rerun. Outputs: sweep.csv, sweep.md and heatmaps (PNG) of success rate, collision rate and
lateral jerk over the first two swept parameters (a line plot when one parameter is swept).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrl_mujoco.config import CONDITION_FIELDS, ScenarioConfig

PLOTTED = (("success_rate", "success %"), ("collision_rate", "collision %"),
           ("jerk_lat_rms", "lateral jerk RMS m/s³"))
CSV_METRICS = ("success_rate", "collision_rate", "lane_invasion_rate", "total_average_reward",
               "jerk_long_rms", "jerk_lat_rms", "accel_lat_p95", "comfort_fraction",
               "min_gap_m", "time_to_goal_s", "mean_episode_seconds")


def parse_param(text: str) -> tuple[str, list[float]]:
    """'NAME=V1,V2,...' -> (name, values), each value validated against the scenario config."""
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not name or not values.strip():
        raise ValueError(f"--param '{text}' must look like NAME=V1,V2,...")
    if name not in CONDITION_FIELDS:
        raise ValueError(f"--param: unknown parameter '{name}' (known: "
                         f"{', '.join(CONDITION_FIELDS)})")
    out = []
    for item in values.split(","):
        try:
            value = float(item)
        except ValueError:
            raise ValueError(f"--param {name}: '{item.strip()}' is not a number") from None
        ScenarioConfig.from_overrides(**{name: value})  # ValueError names field and range
        out.append(value)
    if len(set(out)) != len(out):
        raise ValueError(f"--param {name}: repeated value in '{values}'")
    return name, out


@dataclass(frozen=True)
class Point:
    policy: str  # 'slot-pid' or a run folder
    values: tuple[tuple[str, float], ...]

    @property
    def name(self) -> str:
        digest = hashlib.sha1(self.policy.encode()).hexdigest()[:8]
        label = Path(self.policy).name if self.policy != "slot-pid" else "slot-pid"
        cond = "_".join(f"{k}={v:g}" for k, v in self.values)
        return f"{label}-{digest}__{cond}"


def points(policies: list[str], params: list[tuple[str, list[float]]]) -> list[Point]:
    names = [n for n, _ in params]
    if len(set(names)) != len(names):
        raise ValueError("--param: a parameter is given twice")
    combos = itertools.product(*[values for _, values in params])
    return [Point(p, tuple(zip(names, combo))) for combo in combos for p in policies]


def run_point(point: Point, episodes: int, seed: int, out: str) -> dict[str, Any]:
    import torch

    from eval.evaluation import evaluate
    from hrl_mujoco.cli import load_policy, write_json_atomic
    from hrl_mujoco.env import LaneChangeEnv

    torch.set_num_threads(1)
    done = Path(out) / "points" / f"{point.name}.json"
    if done.exists():
        return json.loads(done.read_text())
    label, policy, overrides = load_policy(point.policy)
    scenario = {"noise_std": 0.0, **overrides, **dict(point.values)}
    metrics = evaluate(lambda: LaneChangeEnv(**scenario), policy, episodes, seed,
                       progress=False, desc=point.name, detailed=True)
    result = {"policy": point.policy, "label": label, "values": dict(point.values),
              "scenario_overrides": scenario, "metrics": metrics}
    done.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(done, result)
    return json.loads(done.read_text())


def write_outputs(results: list[dict[str, Any]], params: list[tuple[str, list[float]]],
                  out: Path, command: str) -> list[str]:
    names = [n for n, _ in params]
    header = ["policy", *names, *CSV_METRICS]
    lines = [",".join(header)]
    for r in results:
        m = r["metrics"]
        cells = [r["label"], *(repr(r["values"][n]) for n in names)]
        cells += ["" if m.get(k) is None else repr(m[k]) for k in CSV_METRICS]
        lines.append(",".join(cells))
    _write(out / "sweep.csv", "\n".join(lines) + "\n")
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
    _write(out / "sweep.md", "\n".join(md) + "\n")
    written = [str(out / "sweep.csv"), str(out / "sweep.md")]
    written += plot(results, params, out)
    return written


def _num(value, decimals: int = 2) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{decimals}f}"


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def plot(results: list[dict[str, Any]], params: list[tuple[str, list[float]]],
         out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = list(dict.fromkeys(r["label"] for r in results))
    names = [n for n, _ in params]
    written = []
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
                grid = np.full((len(v2), len(v1)), np.nan)
                for r in mine:  # further parameters: averaged over
                    i, j = v2.index(r["values"][n2]), v1.index(r["values"][n1])
                    value = r["metrics"].get(key)
                    if value is not None:
                        grid[i, j] = value if np.isnan(grid[i, j]) else 0.5 * (grid[i, j] + value)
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
        path = out / f"heatmap_{key}.png"
        tmp = path.with_name(f".{path.stem}.partial.png")
        fig.savefig(tmp, dpi=100)
        plt.close(fig)
        os.replace(tmp, path)
        written.append(str(path))
    return written
