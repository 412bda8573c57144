"""Table I and Figure 5 from finished cells: rows with intervals, the paper's claims judged,
markdown, csv and the training curves.

A cell result is the dict that ``hrl_mujoco.studies.table`` keeps per (method, noise, seed):
``cell`` (method, noise, seed), ``metrics`` (the evaluation's keys), ``settings`` and ``curve``
(rows of episode, success_rate, mean_return). The method order and the paper's numbers come in
as arguments: their one source is ``hrl_mujoco.agent.methods``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .statistics import Judgement, bootstrap_ci, finite, format_interval, judge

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
    """One row per (method, noise) present, in ``methods`` order: (mean, low, high) per column
    (95% bootstrap over seeds, eval/statistics.py), the seed values behind them, the number of
    seeds and the paper's row (or None)."""
    rows = []
    for method in methods:
        for noise in (False, True):
            cells = [r for r in results if r["cell"]["method"] == method
                     and r["cell"]["noise"] == noise]
            if not cells:
                continue
            row: dict[str, Any] = {"method": method, "noise": noise, "seeds": len(cells),
                                   "values": {}}
            for key, _, _ in COLUMNS:
                values = [c["metrics"].get(key) for c in cells]
                row["values"][key] = values
                row[key] = bootstrap_ci(values)
            row["paper"] = paper.get((method, noise))
            rows.append(row)
    return rows


def _row(rows, method, noise):
    return next((r for r in rows if r["method"] == method and r["noise"] == noise), None)


def _pid_rows(rows):
    return [r for r in rows if r["method"].endswith("pid") or r["method"] == "hddqn-pid-lstm"]


# How strongly each verdict supports a claim: a claim made of several comparisons takes its
# weakest one.
_STRENGTH = {"holds": 3, "marginal": 2, "not significant": 1, "does not hold": 0}


def _weakest(judgements: Sequence[Judgement]) -> Judgement:
    return min(judgements, key=lambda j: (_STRENGTH.get(j.verdict, 1), j.difference[1]))


def check_claims(rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, str, str]]:
    """The paper's claims, each judged on the seed means by the bootstrap of the difference
    and by Welch's t-test (statistics.judge): (claim, verdict, the figures behind it)."""
    claims = []
    direct = _row(rows, "hddqn", False)
    pid = [r for r in _pid_rows(rows) if not r["noise"]]
    if direct and pid:
        invasions = [x for r in pid for x in finite(r["values"]["lane_invasion_rate"])]
        judged = [judge(direct["values"]["lane_invasion_rate"],
                        r["values"]["lane_invasion_rate"]) for r in pid]
        if any(x > 0.0 for x in invasions):
            v = "does not hold (a PID row has lane invasions)"
        else:
            v = _weakest(judged).verdict
        claims.append(("PID rows show no lane invasions while direct control does (no noise)",
                       v, "; ".join(j.text(f"hddqn - {r['method']}")
                                    for r, j in zip(pid, judged))))
        # The paper: "trajectory tracking through PID resulted in smooth and stable
        # maneuvers, which reduced jerk"; judged on each axis.
        for key, axis in (("jerk_lat_rms", "lateral"), ("jerk_long_rms", "longitudinal")):
            judged = [judge(direct["values"][key], r["values"][key]) for r in pid]
            claim = f"PID tracking is smoother than direct control: {axis} jerk RMS (no noise)"
            claims.append((claim, _weakest(judged).verdict,
                           "; ".join(j.text(f"hddqn - {r['method']}", 2)
                                     for r, j in zip(pid, judged))))
    h, f = _row(rows, "hddqn-pid", False), _row(rows, "ddqn-pid", False)
    if h and f:
        j = judge(h["values"]["success_rate"], f["values"]["success_rate"])
        claims.append(("the hierarchy beats flat DDQN on success (no noise)", j.verdict,
                       j.text("hddqn-pid - ddqn-pid, success %")))
        j = judge(f["values"]["convergence_episode"], h["values"]["convergence_episode"])
        claims.append(("the hierarchy converges in fewer episodes than flat DDQN", j.verdict,
                       j.text("ddqn-pid - hddqn-pid, episodes to 90%", 0)))
    lstm = _row(rows, "hddqn-pid-lstm", True)
    for other in ("hddqn-pid", "slot-pid"):
        o = _row(rows, other, True)
        if lstm and o:
            j = judge(lstm["values"]["success_rate"], o["values"]["success_rate"])
            claims.append((f"under noise the LSTM variant beats {other} on success", j.verdict,
                           j.text(f"hddqn-pid-lstm - {other}, success %")))
    return claims


def table_markdown(rows: Sequence[Mapping[str, Any]], settings: Mapping[str, Any],
                   command: str) -> str:
    scenario = settings.get("scenario") or {}
    lines = ["# Table I, reproduced in MuJoCo\n",
             f"Command: `{command}`\n",
             (f"{settings['episodes']} training episodes and {settings['eval_episodes']} "
              f"evaluation episodes per cell; mean over seeds [95% bootstrap interval over "
              f"seeds]; noise_std {settings['noise_std']} on the noisy rows"
              + (f"; scenario {scenario}" if scenario else "")
              + ". Paper: one run each, in CARLA.\n"),
             "| Method | Noise | Seeds | " + " | ".join(t for _, t, _ in COLUMNS)
             + " | Paper: reward / invasion / collision / success |",
             "|" + " --- |" * (len(COLUMNS) + 4)]
    for r in rows:
        paper = ("{:.0f} / {} / {} / {}".format(*r["paper"]) if r["paper"] else "not in paper")
        lines.append(f"| {r['method']} | {'yes' if r['noise'] else 'no'} | {r['seeds']} | "
                     + " | ".join(format_interval(r[k], d) for k, _, d in COLUMNS) + f" | {paper} |")
    lines += ["", "## The paper's claims", "",
              ("Each judged twice on the seed means: the 95% percentile-bootstrap interval of "
               "the difference (above zero: holds, below: does not hold, holding zero: not "
               "significant) and Welch's t-test (two-sided, p < 0.05). A verdict stands where "
               "both agree; where they disagree it is marginal, with the seeds per row a "
               "Welch test would need at 80% power. A claim made of several comparisons takes "
               "its weakest."), "",
              "| Claim | Verdict | Difference [95% interval], Welch's p |",
              "| --- | --- | --- |"]
    claims = check_claims(rows)
    lines += [f"| {c} | {v} | {f} |" for c, v, f in claims]
    if not claims:
        lines += ["| (none: every claim compares rows this table does not have) | | |"]
    lines.append("")
    return "\n".join(lines)


def table_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    header = ["method", "noise", "seeds"] + [f"{k}{s}" for k, _, _ in COLUMNS
                                              for s in ("_mean", "_lo", "_hi")]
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
    from hrl_mujoco.eval.pyplot import pyplot

    plt = pyplot()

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
