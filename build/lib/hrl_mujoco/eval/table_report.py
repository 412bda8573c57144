"""Table I and Figure 5 from finished cells: rows with intervals, the paper's claims judged,
markdown, csv and the training curves.

A cell result is the dict that ``hrl_mujoco.studies.table`` keeps per (method, noise, seed):
``cell`` (method, noise, seed), ``metrics`` (the evaluation's keys), ``settings`` and ``curve``
(rows of episode, success_rate, mean_return). The method order and the paper's numbers come in
as arguments: their one source is ``hrl_mujoco.methods``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .statistics import mean_ci

COLUMNS = (  # (metrics key, column title, decimals)
    ("total_average_reward", "Total average reward", 0),
    ("lane_invasion_rate", "Lane invasion %", 1),
    ("collision_rate", "Collision %", 1),
    ("success_rate", "Success %", 1),
    ("jerk_long_rms", "Long. jerk RMS m/s³", 2),
    ("jerk_lat_rms", "Lat. jerk RMS m/s³", 2),
    ("accel_lat_p95", "Lat. accel p95 m/s²", 2),
    ("comfort_fraction", "Comfort fraction", 3),
    ("min_gap_m", "Min gap m", 2),
    ("time_to_goal_s", "Time to goal s", 1),
    ("convergence_episode", "Episodes to 90% success", 0),
)
CONVERGENCE_RATE = 90.0  # % running success that counts as converged

# The paper's Table I: (total average reward, lane invasion %, collision %, success %).
PaperRow = tuple[float, float, float, float]


def convergence_episode(progress: Sequence[Mapping[str, str]], warmup: int,
                        window: int) -> float:
    """First training episode whose running success rate (over a full window of learning
    episodes, the warm start not counted) reached 90% (NaN: never)."""
    for row in progress:
        if (int(row["episode"]) >= warmup + window - 1
                and float(row["success_rate"]) >= CONVERGENCE_RATE):
            return float(row["episode"])
    return math.nan


def summarise(results: Sequence[Mapping[str, Any]], methods: Sequence[str],
              paper: Mapping[tuple[str, bool], PaperRow]) -> list[dict[str, Any]]:
    """One row per (method, noise) present, in ``methods`` order: (mean, CI half-width) per
    column, the number of seeds and the paper's row (or None)."""
    rows = []
    for method in methods:
        for noise in (False, True):
            cells = [r for r in results if r["cell"]["method"] == method
                     and r["cell"]["noise"] == noise]
            if not cells:
                continue
            row: dict[str, Any] = {"method": method, "noise": noise, "seeds": len(cells)}
            for key, _, _ in COLUMNS:
                row[key] = mean_ci([c["metrics"].get(key) for c in cells])
            row["paper"] = paper.get((method, noise))
            rows.append(row)
    return rows


def _fmt(value: tuple[float, float], decimals: int) -> str:
    mean, half = value
    if not math.isfinite(mean):
        return "n/a"
    text = f"{mean:.{decimals}f}"
    return text if not math.isfinite(half) else f"{text} ± {half:.{decimals}f}"


def _row(rows, method, noise):
    return next((r for r in rows if r["method"] == method and r["noise"] == noise), None)


def _interval(r: Mapping[str, Any], key: str) -> tuple[float, float]:
    m, h = r[key]
    h = 0.0 if not math.isfinite(h) else h
    return m - h, m + h


def check_claims(rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, str, str]]:
    """The paper's claims: (claim, verdict, the figures behind it)."""
    claims = []
    pid = [r for r in rows if r["method"].endswith("pid") or r["method"] == "hddqn-pid-lstm"]
    direct = [r for r in rows if r["method"] == "hddqn"]
    if pid and direct:
        worst_pid = max(_interval(r, "lane_invasion_rate")[1] for r in pid)
        direct_lo = min(_interval(r, "lane_invasion_rate")[0] for r in direct)
        direct_mean = min(r["lane_invasion_rate"][0] for r in direct)
        verdict = ("does not hold" if worst_pid > 0.0 or direct_mean == 0.0
                   else "holds" if direct_lo > 0.0 else "not significant")
        claims.append(("PID rows show no lane invasions while direct control does", verdict,
                       (f"PID upper bound {worst_pid:.1f}%, direct control mean "
                        f"{direct_mean:.1f}%, lower bound {direct_lo:.1f}%")))
    h, f = _row(rows, "hddqn-pid", False), _row(rows, "ddqn-pid", False)
    if h and f:
        h_lo, _ = _interval(h, "success_rate")
        _, f_hi = _interval(f, "success_rate")
        verdict = ("holds" if h_lo > f_hi else "does not hold"
                   if h["success_rate"][0] <= f["success_rate"][0] else "not significant")
        claims.append(("the hierarchy beats flat DDQN on success (no noise)", verdict,
                       (f"hddqn-pid {_fmt(h['success_rate'], 1)}%, ddqn-pid "
                        f"{_fmt(f['success_rate'], 1)}%")))
        hc, fc = h["convergence_episode"][0], f["convergence_episode"][0]
        if math.isfinite(hc) and math.isfinite(fc):
            _, h_hi = _interval(h, "convergence_episode")
            f_lo, _ = _interval(f, "convergence_episode")
            verdict = ("does not hold" if hc >= fc else "holds" if h_hi < f_lo
                       else "not significant")
        else:
            verdict = "undecided (a method never reached 90%)"
        claims.append(("the hierarchy converges in fewer episodes than flat DDQN", verdict,
                       (f"episodes to 90%: hddqn-pid {_fmt(h['convergence_episode'], 0)}, "
                        f"ddqn-pid {_fmt(f['convergence_episode'], 0)}")))
    lstm = _row(rows, "hddqn-pid-lstm", True)
    for other in ("hddqn-pid", "slot-pid"):
        o = _row(rows, other, True)
        if lstm and o:
            l_lo, _ = _interval(lstm, "success_rate")
            _, o_hi = _interval(o, "success_rate")
            verdict = ("holds" if l_lo > o_hi else "does not hold"
                       if lstm["success_rate"][0] <= o["success_rate"][0] else "not significant")
            claims.append((f"under noise the LSTM variant beats {other} on success", verdict,
                           (f"hddqn-pid-lstm {_fmt(lstm['success_rate'], 1)}%, {other} "
                            f"{_fmt(o['success_rate'], 1)}%")))
    return claims


def table_markdown(rows: Sequence[Mapping[str, Any]], settings: Mapping[str, Any],
                   command: str) -> str:
    lines = ["# Table I, reproduced in MuJoCo\n",
             f"Command: `{command}`\n",
             (f"{settings['episodes']} training episodes and {settings['eval_episodes']} "
              f"evaluation episodes per cell; mean ± 95% confidence interval over seeds "
              f"(Student t); noise_std {settings['noise_std']} on the noisy rows. Paper: one run "
              f"each, in CARLA.\n"),
             "| Method | Noise | Seeds | " + " | ".join(t for _, t, _ in COLUMNS)
             + " | Paper: reward / invasion / collision / success |",
             "|" + " --- |" * (len(COLUMNS) + 4)]
    for r in rows:
        paper = ("{:.0f} / {} / {} / {}".format(*r["paper"]) if r["paper"] else "not in paper")
        lines.append(f"| {r['method']} | {'yes' if r['noise'] else 'no'} | {r['seeds']} | "
                     + " | ".join(_fmt(r[k], d) for k, _, d in COLUMNS) + f" | {paper} |")
    lines += ["", "## The paper's claims", "", "| Claim | Verdict | Figures |",
              "| --- | --- | --- |"]
    claims = check_claims(rows)
    lines += [f"| {c} | {v} | {f} |" for c, v, f in claims]
    if not claims:
        lines += ["| (none: every claim compares rows this table does not have) | | |"]
    lines.append("")
    return "\n".join(lines)


def table_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    header = ["method", "noise", "seeds"] + [f"{k}{s}" for k, _, _ in COLUMNS
                                              for s in ("_mean", "_ci95")]
    lines = [",".join(header)]
    for r in rows:
        values = [r["method"], str(int(r["noise"])), str(r["seeds"])]
        for k, _, _ in COLUMNS:
            values += ["" if not math.isfinite(v) else repr(v) for v in r[k]]
        lines.append(",".join(values))
    return "\n".join(lines) + "\n"


def training_curves_figure(results: Sequence[Mapping[str, Any]], methods: Sequence[str]):
    """Figure 5: running success rate and return against episode; mean line, band min..max.
    None when no cell has a training curve (the slot rule alone)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trained = [r for r in results if r["curve"]]
    if not trained:
        return None
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    for col, noise in enumerate((False, True)):
        for method in methods:
            cells = [r for r in trained if r["cell"]["method"] == method
                     and r["cell"]["noise"] == noise]
            if not cells:
                continue
            n = min(len(c["curve"]) for c in cells)
            episodes = np.array([float(row["episode"]) for row in cells[0]["curve"][:n]])
            for row_index, key in enumerate(("success_rate", "mean_return")):
                values = np.array([[float(row[key]) for row in c["curve"][:n]] for c in cells])
                ax = axes[row_index, col]
                line, = ax.plot(episodes, values.mean(axis=0), label=method)
                ax.fill_between(episodes, values.min(axis=0), values.max(axis=0),
                                color=line.get_color(), alpha=0.2)
        axes[0, col].set_title(f"{'with' if noise else 'without'} observation noise")
        axes[0, col].set_ylabel("running success rate [%] (window 100)")
        axes[1, col].set_ylabel("running mean return")
        axes[1, col].set_xlabel("training episode")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Training curves (paper Fig. 5): mean over seeds, band = min..max")
    fig.tight_layout()
    return fig
