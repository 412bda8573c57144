"""The vehicle checks' published figures (hrl_mujoco/studies/vehicle_check.py's results/vehicle):
docs/vehicle-dynamics.md's table for the default car and the BMW against the references.
"""

from __future__ import annotations

from typing import Any

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources

VEHICLE_REPORTS = ("results/vehicle/default/report.json", "results/vehicle/bmw_320i/report.json")
BRAKE_MUS = (1.0, 0.5, 0.2)


def _braking(r: dict[str, Any], v0: float) -> list[dict[str, Any]]:
    runs = {(b["mu"], b["v0_m_s"]): b for b in r["braking"]}
    return [runs[(mu, v0)] for mu in BRAKE_MUS]


def _vehicle_column(r: dict[str, Any]) -> list[str]:
    steps = r["step_steer"]
    turn, power, step = r["braking_in_turn"], r["power_on_in_turn"], r["friction_step"]
    accel = next(iter(r["acceleration"].values()))
    mb_accel = (f"MB diverges at {accel['multi_body_diverged_at_s']:.1f} s"
                if accel.get("multi_body_diverged_at_s") is not None
                else f"MB {accel['multi_body_seconds_1_m_s_to_50_kmh']:.2f}")
    mb_step, no_tc = step["multi_body_no_assists"], power["no_traction_control"]

    def no_abs(v0: float) -> str:
        return " / ".join(f"{b['no_abs']['distance_over_limit']:.3f} "
                          f"({b['multi_body_no_abs']['distance_over_limit']:.3f})"
                          for b in _braking(r, v0))

    return [
        " / ".join(f"{s['steady_ratio']:.3f}" for s in steps),
        " / ".join(f"{s['t90_ratio']:.2f}" for s in steps),
        " / ".join(f"{b['abs']['distance_over_limit']:.3f}" for b in _braking(r, 15.0)),
        " / ".join(f"{b['abs']['distance_over_limit']:.3f}" for b in _braking(r, 25.0)),
        no_abs(15.0), no_abs(25.0),
        " / ".join(f"{b['abs']['mfdd_mu_g']:.3f}" for b in _braking(r, 15.0)),
        (f"{turn['abs']['circle_heading_share']:.2f} / {turn['no_abs']['circle_heading_share']:.2f}"
         f" ({turn['multi_body_no_abs']['circle_heading_share']:.2f})"),
        (f"{no_tc['time_to_yaw_0.5_rad_s']:.2f} s "
         f"({power['multi_body_no_traction_control']['time_to_yaw_0.5_rad_s']:.2f} s); "
         f"{power['traction_control']['time_to_yaw_0.5_rad_s']:.2f} s"),
        (f"{step['no_assists']['path_deviation_m']:.3f} m ({mb_step['path_deviation_m']:.3f}), "
         f"{step['no_assists']['offset_from_dry_at_end_m']:+.3f} m "
         f"({mb_step['offset_from_dry_at_end_m']:+.3f})"),
        f"{accel['mujoco_seconds_1_m_s_to_50_kmh']:.2f} ({mb_accel})",
        f"{sum(r['checks'].values())} of {len(r['checks'])}",
    ]


def vehicle_checks(src: Sources) -> str:
    """docs/vehicle-dynamics.md: vehicle-check's figures for the default car and the BMW."""
    titles = [
        "steady yaw rate after a step steer, 8 / 15 / 25 m/s (ST = 1)",
        "yaw-rate rise time t90, 8 / 15 / 25 m/s (ST = 1)",
        "full brake with ABS from 15 m/s, distance over the friction limit, mu 1 / 0.5 / 0.2",
        "... from 25 m/s",
        "full brake without ABS from 15 m/s, same (MB's in brackets)",
        "... from 25 m/s",
        "mean fully developed deceleration with ABS from 15 m/s, mu 1 / 0.5 / 0.2 (mu g = 1)",
        ("braking in a turn (15 m/s, 57 m circle, mu 1): heading turned from pedal to stop over "
         "the circle's; ABS / no ABS (MB no ABS)"),
        ("power on in a turn (mu 0.2, 4 m/s, full throttle): time to 0.5 rad of yaw without "
         "traction control (MB); with it"),
        ("mu 1 -> 0.2 halfway through a 3 s lane change at 50 km/h: largest deviation from the "
         "dry path (MB), end offset (MB)"),
        "1 m/s to 50 km/h, full throttle (s)",
        "checks passed",
    ]
    columns = [_vehicle_column(src.json(n)) for n in VEHICLE_REPORTS]
    return markdown_table(["figure (against the reference)", "default car", "bmw_320i"],
                          [[t, *cells] for t, *cells in zip(titles, *columns)])


BLOCKS: dict[str, BlockSpec] = {
    "vehicle-checks": BlockSpec(VEHICLE_REPORTS, vehicle_checks),
}
