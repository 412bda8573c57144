"""PID tuning's published figures (hrl_mujoco/studies/tuning.py): what ``tune-pid`` identified,
designed and checked on every vehicle and the slot rule with each vehicle's gains
(results/pid/vehicles/README.md), and tune-pid's wall time against its target
(benchmarks/README.md).
"""

from __future__ import annotations

from pathlib import Path

from hrl_mujoco.eval.doc_blocks import markdown_table, span
from hrl_mujoco.studies.blocks import BlockSpec, Sources, dash, made_by, meets

PID_VEHICLES = ("default", "ford_escort", "bmw_320i", "vw_vanagon", "heavy_fwd")
PID_REPORTS = tuple(f"results/pid/vehicles/{v}/report.json" for v in PID_VEHICLES)
PID_EVALS = tuple(f"results/pid/vehicles/eval/{v}_{s}_{g}_gains.json" for v in PID_VEHICLES
                  for s in ("paper", "urban50") for g in ("own", "default")
                  if not (v == "default" and g == "default"))
HEADING_SETTLING_FLOOR_S = 2.0  # the heading spec without a rate limit (tuning_plan.py)


def pid_tuning(src: Sources) -> str:
    """results/pid/vehicles/README.md: what tune-pid identified, designed and checked."""
    out = []
    for vehicle, name in zip(PID_VEHICLES, PID_REPORTS):
        r = src.json(name)
        speed, steering = r["identification"]["speed"], r["identification"]["steering"]
        limits, valid = r.get("derived_limits") or {}, r["validation"]
        step, heading = valid["speed_step"], valid["heading_step"]
        spec = limits.get("heading_settling_spec_s", HEADING_SETTLING_FLOOR_S)
        changes = {c["choice"]: c for c in valid["lane_change"]}
        minimum = limits.get("lane_change_minimum_distance_m")
        out.append([
            vehicle, f"{sum(r['checks'].values())} of {len(r['checks'])}",
            span([p["K"] / p["tau"] for p in speed], 2), span([p["tau"] for p in speed], 0),
            span([p["L"] for p in steering], 3),
            (f"{dash([1000 * p['tau'] for p in steering], 0)} + "
             f"{dash([1000 * p['theta'] for p in steering], 0)}"),
            f"{step['overshoot_pct']:.2f}% / {step['settling_time_s']:.2f} s",
            " / ".join(f"{h['settling_time_s']:.2f}" for h in heading) + f" ({spec:.2f})",
            f"{limits.get('lateral_back_off', 1.0):.3f}",
            " / ".join(f"{changes[c]['lateral_overshoot_m']:.3f}"
                       for c in ("sharp", "normal", "wide")),
            " / ".join(f"{minimum[c]:.1f}" for c in ("sharp", "normal", "wide"))
            if minimum else "no rate limit"])
    return markdown_table([
        "vehicle", "checks met", "K/tau [m/s^2 per pedal]", "tau [s]", "L [m]",
        "steering lag + dead time [ms]", "speed step overshoot / settling",
        "heading settling at 2 / 4.7 m/s [s] (spec)", "lateral back-off",
        "lane-change overshoot sharp / normal / wide [m]",
        "minimum lane-change distance at the rate limit [m] (planned 10 / 12 / 14)"], out)


def pid_slot_rule(src: Sources) -> str:
    """results/pid/vehicles/README.md: the slot rule with each vehicle's own gains and the
    default car's."""
    out = []
    for name in PID_EVALS:
        m = src.json(name)
        vehicle, scenario = Path(name).stem.split("_gains")[0].rsplit("_", 2)[:2]
        out.append([vehicle, scenario, m["gains_file"], m["episodes"],
                    f"{m['success_rate']:.1f}", f"{m['collision_rate']:.1f}",
                    f"{m['lane_invasion_rate']:.1f}", m["terminations"].get("off_road", 0),
                    f"{m['total_average_reward']:.1f}", f"{m['lateral_max_m']:.3f}",
                    f"{m['lateral_rms_follow_m']:.3f}", f"{m['jerk_lat_p95']:.2f}",
                    m["violations"]])
    return markdown_table([
        "vehicle", "scenario", "gains", "episodes", "success %", "collision %",
        "lane invasion %", "off road", "average reward", "lateral max [m]",
        "lateral RMS following [m]", "lateral jerk p95 [m/s^3]", "comfort violations"], out)


TUNE_PID = ("benchmarks/results/tune_pid.json", "results/pid/report.json")
DEFAULT_GAINS = "controllers/default_gains.json"
TUNE_PID_TARGET_S = 120.0  # seconds, tune-pid's target for the whole run


def tune_pid_time(src: Sources) -> str:
    """benchmarks/README.md: tune-pid's wall time per phase in its reports, against the target,
    and whether the run gave the committed default gains."""
    gains = src.json(DEFAULT_GAINS)
    rows = []
    for name in TUNE_PID:
        r = src.json(name)
        w = r["wall_seconds"]
        same = all(r["gains"][k] == gains[k] for k in ("longitudinal", "lateral"))
        rows.append([f"`{name}`", f"{w['identification']:.1f} s", f"{w['design']:.1f} s",
                     f"{w['total']:.1f} s",
                     meets(w["total"], TUNE_PID_TARGET_S, at_least=False),
                     "yes" if same else "no"])
    return (markdown_table(["report", "identification", "design", "total",
                            f"total under {TUNE_PID_TARGET_S:g} s",
                            f"gains equal `{DEFAULT_GAINS}`"], rows)
            + "\n\n" + "\n".join(made_by(src, n) for n in TUNE_PID))


BLOCKS: dict[str, BlockSpec] = {
    "pid-tuning": BlockSpec(PID_REPORTS, pid_tuning),
    "pid-slot-rule": BlockSpec(PID_EVALS, pid_slot_rule),
    "tune-pid-time": BlockSpec((*TUNE_PID, DEFAULT_GAINS), tune_pid_time),
}
