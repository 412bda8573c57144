"""The transfer study's published figures (hrl_mujoco/studies/transfer.py's results/scenarios
and results/transfer): the slot rule on each preset and model, the agent trained per preset and
model, and the differences docs/scenarios.md's prose rests on; README's headline of them.
"""

from __future__ import annotations

from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.eval.doc_blocks import markdown_table, number
from hrl_mujoco.eval.statistics import format_interval, judge
from hrl_mujoco.studies.blocks import MODELS, BlockSpec, Sources

SCENARIOS = "results/scenarios/cells.json"
NO_ASSISTS = "results/scenarios/icy_no_assists/cells.json"
TRANSFER_BY_PRESET = {p: f"results/transfer/{p}/cells.json" for p in ("dense", "icy")}
TRANSFER = tuple(TRANSFER_BY_PRESET.values())


def _transfer_row(rows: list[dict[str, Any]], method: str, scenario: str, trained_on: str,
                  evaluated_on: str, where: str) -> dict[str, Any]:
    row = next((r for r in rows if (r["method"], r["scenario"], r["trained_on"],
                                    r["evaluated_on"]) == (method, scenario, trained_on,
                                                           evaluated_on)), None)
    if row is None:
        raise UserError(f"report: {where} has no row {method} {scenario} trained on "
                        f"{trained_on}, evaluated on {evaluated_on}")
    return row


def _rule_success(src: Sources, name: str, scenario: str, interval: bool) -> list[str]:
    rows = src.json(name)["rows"]
    return [format_interval(r["success_rate"], 1) if interval else number(r["success_rate"][0], 1)
            for r in (_transfer_row(rows, "slot-pid", scenario, "-", m, name) for m in MODELS)]


def _terminations(src: Sources, name: str, scenario: str, model: str) -> tuple[dict[str, int], int]:
    counts: dict[str, int] = {}
    for unit in src.json(name)["units"]:
        if unit["unit"]["scenario"] == scenario and unit["unit"]["method"] == "slot-pid":
            for end, n in unit["evaluations"][model]["terminations"].items():
                counts[end] = counts.get(end, 0) + n
    return counts, sum(counts.values())


def scenarios_headline(src: Sources) -> str:
    """README: the slot rule on `dense` and `icy`, with and without the assists."""
    counts, total = _terminations(src, NO_ASSISTS, "icy", "mujoco")
    lost = counts.get("loss_of_control", 0)
    how = f"in all {total}" if lost == total else f"in {lost} of {total}"
    rows = [["`dense` (IDM platoon)", "default", " / ".join(_rule_success(src, SCENARIOS, "dense",
                                                                        False))],
            ["`icy` (mu 0.2, 50 km/h)", "default", " / ".join(_rule_success(src, SCENARIOS, "icy",
                                                                          False))],
            ["`icy`", "no traction or stability control",
             " / ".join(_rule_success(src, NO_ASSISTS, "icy", False))
             + f" (MuJoCo: loss of control {how})"]]
    return markdown_table(["preset", "car", "success on MuJoCo / single-track / kinematic %"], rows)


def scenarios_rule(src: Sources) -> str:
    """docs/scenarios.md: the slot rule on each preset and model, with intervals."""
    rows = [[f"`{p}`", *_rule_success(src, SCENARIOS, p, True)]
            for p in ("paper", "dense", "urban50", "wet", "icy")]
    rows.append(["`icy`, no traction or stability control", *_rule_success(src, NO_ASSISTS, "icy",
                                                                            True)])
    return markdown_table(["preset", "MuJoCo", "single-track", "kinematic"], rows)


def transfer_trained(src: Sources) -> str:
    """docs/scenarios.md: hddqn-pid-lstm trained per preset and model, scored on every model."""
    out = []
    for scenario, name in TRANSFER_BY_PRESET.items():
        rows = src.json(name)["rows"]
        for method, trained in (("slot-pid", "-"), ("hddqn-pid-lstm", "mujoco"),
                                ("hddqn-pid-lstm", "kinematic")):
            got = [_transfer_row(rows, method, scenario, trained, m, name) for m in MODELS]
            out.append([f"`{scenario}`", method, "(rule)" if trained == "-" else trained,
                        " / ".join(format_interval(r["success_rate"], 1) for r in got),
                        format_interval(got[0]["lane_invasion_rate"], 1),
                        " / ".join(number(r["jerk_lat_rms"][0], 2) for r in got)])
    return markdown_table(["preset", "method", "trained on", "success on MuJoCo / ST / KS",
                           "lane invasion on MuJoCo",
                           "lat. jerk RMS on MuJoCo / ST / KS, m/s³"], out)


# (preset, what is compared, A as (method, trained on, evaluated on), B likewise, metric,
# decimals): the transfer study's differences that docs/scenarios.md's prose rests on.
TRANSFER_COMPARISONS = (
    ("dense", "trained on KS minus trained on MuJoCo, on MuJoCo",
     ("hddqn-pid-lstm", "kinematic", "mujoco"), ("hddqn-pid-lstm", "mujoco", "mujoco"),
     "success_rate", 1),
    ("dense", "trained on KS minus trained on MuJoCo, on MuJoCo",
     ("hddqn-pid-lstm", "kinematic", "mujoco"), ("hddqn-pid-lstm", "mujoco", "mujoco"),
     "jerk_lat_rms", 2),
    ("dense", "the MuJoCo-trained agent minus the rule, on MuJoCo",
     ("hddqn-pid-lstm", "mujoco", "mujoco"), ("slot-pid", "-", "mujoco"), "success_rate", 1),
    ("icy", "trained on KS minus trained on MuJoCo, on MuJoCo",
     ("hddqn-pid-lstm", "kinematic", "mujoco"), ("hddqn-pid-lstm", "mujoco", "mujoco"),
     "jerk_lat_rms", 2),
    ("icy", "the rule on KS minus on MuJoCo",
     ("slot-pid", "-", "kinematic"), ("slot-pid", "-", "mujoco"), "jerk_lat_rms", 2),
)
METRIC_NAMES = {"success_rate": "success %", "jerk_lat_rms": "lat. jerk RMS m/s³"}


def transfer_comparisons(src: Sources) -> str:
    """docs/scenarios.md: the transfer study's differences judged on the seed means by the
    bootstrap and Welch's t-test, as Table I's claims are."""
    rows = []
    for scenario, what, a, b, metric, decimals in TRANSFER_COMPARISONS:
        name = TRANSFER_BY_PRESET[scenario]
        values = [_transfer_row(src.json(name)["rows"], m, scenario, t, e, name)["values"][metric]
                  for m, t, e in (a, b)]
        j = judge(*values)
        mean, lo, hi = j.difference
        p = "p < 0.001" if j.welch_p < 0.001 else f"{j.welch_p:.3f}"
        rows.append([f"`{scenario}`", f"{a[0]}: {what}", METRIC_NAMES[metric],
                     f"{mean:+.{decimals}f} [{lo:+.{decimals}f}, {hi:+.{decimals}f}]", p,
                     j.verdict, str(j.seeds_needed) if j.seeds_needed else ""])
    return markdown_table(["preset", "comparison", "metric", "difference [95%]", "Welch p",
                           "verdict (bootstrap and Welch)", "seeds per row to decide"], rows)


BLOCKS: dict[str, BlockSpec] = {
    "scenarios-headline": BlockSpec((SCENARIOS, NO_ASSISTS), scenarios_headline),
    "scenarios-rule": BlockSpec((SCENARIOS, NO_ASSISTS), scenarios_rule),
    "transfer-trained": BlockSpec(TRANSFER, transfer_trained),
    "transfer-comparisons": BlockSpec(TRANSFER, transfer_comparisons),
}
