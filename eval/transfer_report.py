"""The transfer matrix: policies trained on one vehicle model, evaluated on every model.

Pure: takes the kept results of ``hrl-mujoco transfer`` (one per trained policy or rule, with
its metrics per evaluation model) and returns rows, text and figures. Intervals are the 95%
bootstrap over seeds of eval/statistics.py; "fidelity matters" is judged on the bootstrap of a
difference of seed means (the same test as Table I's claims).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .statistics import bootstrap_ci, bootstrap_difference, format_interval, verdict

# verdict() of a difference (cheap - MuJoCo), in the words of this question.
WORDS = {"holds": "higher", "does not hold": "lower", "not significant": "no significant difference"}

METRICS = (  # (metrics key, title, decimals)
    ("success_rate", "Success %", 1),
    ("collision_rate", "Collision %", 1),
    ("lane_invasion_rate", "Lane invasion %", 1),
    ("jerk_lat_rms", "Lat. jerk RMS m/s³", 2),
    ("jerk_long_rms", "Long. jerk RMS m/s³", 2),
)
SCENARIO_METRICS = (  # on CommonRoad scenario files (hrl_mujoco/studies/scenario_transfer.py)
    ("goal_rate", "Goal %", 1),
    ("collision_rate", "Collision %", 1),
    ("off_road_rate", "Off road %", 1),
    ("loss_of_control_rate", "Loss of control %", 1),
    ("mean_rms_jerk", "Long. jerk RMS m/s³", 2),
)
REFERENCE = "mujoco"  # the model that counts as the truth: the highest rung
RULE_TRAINING = "-"  # the training model of a rule (none)


def summarise(results: Sequence[Mapping[str, Any]], metrics: Sequence[tuple] = METRICS
              ) -> list[dict[str, Any]]:
    """One row per (method, scenario, training model, evaluation model): (mean, low, high) per
    metric of ``metrics`` ((key, title, decimals)) and the seed values behind them."""
    groups: dict[tuple[str, str, str, str], list[Mapping[str, Any]]] = {}
    for r in results:
        unit = r["unit"]
        for dynamics, figures in r["evaluations"].items():
            key = (unit["method"], unit["scenario"], unit["dynamics"] or RULE_TRAINING, dynamics)
            groups.setdefault(key, []).append(figures)
    rows = []
    for (method, scenario, trained_on, evaluated_on), kept in groups.items():
        row: dict[str, Any] = {"method": method, "scenario": scenario, "trained_on": trained_on,
                               "evaluated_on": evaluated_on, "seeds": len(kept),
                               "values": {}}
        for key, _, _ in metrics:
            values = [m.get(key) for m in kept]
            row["values"][key] = values
            row[key] = bootstrap_ci(values)
        rows.append(row)
    return rows


def _find(rows, method, scenario, trained_on, evaluated_on):
    return next((r for r in rows if (r["method"], r["scenario"], r["trained_on"],
                                     r["evaluated_on"]) == (method, scenario, trained_on,
                                                            evaluated_on)), None)


def findings(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple] = METRICS
             ) -> list[dict[str, Any]]:
    """The two questions per scenario and metric, each a bootstrap of a difference:

    - model gap: the same policy (a rule, or one trained on MuJoCo) scored on a cheap model
      minus on MuJoCo; where it holds, the cheap model misjudges the policy;
    - training gap: trained on a cheap model minus trained on MuJoCo, both scored on MuJoCo;
      where it does not differ, the cheap model is enough to train on.
    """
    out = []
    for r in rows:
        if r["evaluated_on"] == REFERENCE:
            continue
        base = _find(rows, r["method"], r["scenario"], r["trained_on"], REFERENCE)
        if base is not None and r["trained_on"] in (RULE_TRAINING, REFERENCE):
            for key, title, decimals in metrics:
                d = bootstrap_difference(r["values"][key], base["values"][key])
                out.append({"kind": "model gap", "method": r["method"],
                            "scenario": r["scenario"], "model": r["evaluated_on"],
                            "metric": key, "title": title, "decimals": decimals,
                            "difference": d, "verdict": WORDS.get(verdict(d), verdict(d))})
    for r in rows:
        if r["evaluated_on"] != REFERENCE or r["trained_on"] in (RULE_TRAINING, REFERENCE):
            continue
        base = _find(rows, r["method"], r["scenario"], REFERENCE, REFERENCE)
        if base is None:
            continue
        for key, title, decimals in metrics:
            d = bootstrap_difference(r["values"][key], base["values"][key])
            out.append({"kind": "training gap", "method": r["method"], "scenario": r["scenario"],
                        "model": r["trained_on"], "metric": key, "title": title,
                        "decimals": decimals, "difference": d,
                        "verdict": WORDS.get(verdict(d), verdict(d))})
    return out


def _difference(d: tuple[float, float, float], decimals: int) -> str:
    mean, lo, hi = d
    if not math.isfinite(mean):
        return "n/a"
    return f"{mean:+.{decimals}f} [{lo:+.{decimals}f}, {hi:+.{decimals}f}]"


def transfer_markdown(rows: Sequence[Mapping[str, Any]], settings: Mapping[str, Any],
                      command: str, unit_seconds: float | None = None,
                      workers: int | None = None, metrics: Sequence[tuple] = METRICS,
                      notes: Sequence[str] = ()) -> str:
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    models = list(dict.fromkeys(r["evaluated_on"] for r in rows))
    lines = ["# Transfer between vehicle models", "",
             f"Command: `{command}`", "",
             (f"Training episodes {settings['episodes']}, evaluation episodes "
              f"{settings['eval_episodes']} per policy and model (seed s evaluates "
              f"{settings['eval_seed']} + s * {settings['eval_episodes']} onwards); mean and "
              "95% bootstrap interval over seeds."), ""]
    if notes:
        lines += [*notes, ""]
    if unit_seconds is not None:
        text = f"Units' wall time summed: {unit_seconds / 60:.1f} min (one core each"
        if workers:
            text += f"; about {unit_seconds / 60 / workers:.1f} min on {workers} workers"
        lines += [text + ").", ""]
    for scenario in scenarios:
        lines += [f"## {scenario}", "",
                  "| Method | Trained on | Evaluated on | " + " | ".join(
                      t for _, t, _ in metrics) + " |",
                  "|---|---|---|" + "---|" * len(metrics)]
        mine = [r for r in rows if r["scenario"] == scenario]
        order = [RULE_TRAINING, *models]
        for r in sorted(mine, key=lambda r: (r["method"], order.index(r["trained_on"])
                                             if r["trained_on"] in order else len(order),
                                             models.index(r["evaluated_on"]))):
            cells = [format_interval(r[key], d) for key, _, d in metrics]
            lines.append(f"| {r['method']} | {r['trained_on']} | {r['evaluated_on']} | "
                         + " | ".join(cells) + " |")
        lines.append("")
    found = findings(rows, metrics)
    if found:
        lines += ["## Where fidelity matters", "",
                  ("Model gap: the same policy scored on the cheap model minus on MuJoCo. "
                   "Training gap: trained on the cheap model minus trained on MuJoCo, both "
                   "scored on MuJoCo. 'higher' / 'lower': the whole 95% interval of the "
                   "difference is above / below zero."), "",
                  "| Question | Scenario | Method | Model | Metric | Difference [95%] | Verdict |",
                  "|---|---|---|---|---|---|---|"]
        for f in found:
            lines.append(f"| {f['kind']} | {f['scenario']} | {f['method']} | {f['model']} | "
                         f"{f['title']} | {_difference(f['difference'], f['decimals'])} | "
                         f"{f['verdict']} |")
        lines.append("")
    return "\n".join(lines)


def transfer_csv(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple] = METRICS
                 ) -> str:
    head = ["method", "scenario", "trained_on", "evaluated_on", "seeds"]
    for key, _, _ in metrics:
        head += [f"{key}_mean", f"{key}_lo", f"{key}_hi"]
    lines = [",".join(head)]
    for r in rows:
        values = [r["method"], r["scenario"], r["trained_on"], r["evaluated_on"], str(r["seeds"])]
        for key, _, _ in metrics:
            values += [f"{v:.6g}" for v in r[key]]
        lines.append(",".join(values))
    return "\n".join(lines) + "\n"


def heatmap_figures(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple] = METRICS
                    ) -> list[tuple[str, str, Any]]:
    """(scenario, metric key, figure): per trained method a panel of training model (rows) x
    evaluation model (columns); a rule's row, if any, is labelled '(rule)'."""
    from hrl_mujoco.eval.pyplot import pyplot

    plt = pyplot()

    out = []
    models = list(dict.fromkeys(r["evaluated_on"] for r in rows))
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == scenario]
        methods = list(dict.fromkeys(r["method"] for r in mine))
        for key, title, decimals in metrics:
            fig, axes = plt.subplots(1, len(methods), figsize=(3.4 * len(methods) + 1, 3.2),
                                     squeeze=False)
            for ax, method in zip(axes[0], methods):
                trained = list(dict.fromkeys(r["trained_on"] for r in mine
                                             if r["method"] == method))
                grid = np.full((len(trained), len(models)), np.nan)
                for r in mine:
                    if r["method"] == method:
                        grid[trained.index(r["trained_on"]), models.index(r["evaluated_on"])] = (
                            r[key][0])
                rate = key.endswith("rate")
                finite = grid[np.isfinite(grid)]
                lo, hi = (0, 100) if rate else (
                    (float(finite.min()), float(finite.max())) if finite.size else (0, 1))
                im = ax.imshow(grid, cmap="viridis", vmin=lo, vmax=hi, aspect="auto")
                for i in range(len(trained)):
                    for j in range(len(models)):
                        if math.isfinite(grid[i, j]):
                            ax.text(j, i, f"{grid[i, j]:.{0 if rate else decimals}f}",
                                    ha="center", va="center", color="w", fontsize=9)
                ax.set_xticks(range(len(models)), models, fontsize=8)
                ax.set_yticks(range(len(trained)),
                              ["(rule)" if t == RULE_TRAINING else t for t in trained],
                              fontsize=8)
                ax.set_xlabel("evaluated on")
                ax.set_ylabel("trained on")
                ax.set_title(method, fontsize=9)
                fig.colorbar(im, ax=ax, shrink=0.8)
            fig.suptitle(f"{scenario}: {title}")
            fig.tight_layout()
            out.append((scenario, key, fig))
    return out
