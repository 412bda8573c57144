"""Which of a run's timeouts no planner with the PDM planner's bounds can finish (an upper bound,
not a timing: it reads records and the files' goals).

    python benchmarks/goal_reachability.py results/commonroad/benchmark/real_pdm_planner/records.csv \
        [--dynamics mujoco] [--traffic replay] \
        --out results/commonroad/benchmark/real_pdm_planner/goal_reachability.md

For every file that ends in a timeout: the route's length from the start to where it enters
the goal area (the record's ``route_length_m``; where the route reaches no goal lanelet, the
straight distance to the area), the time from the start to the end of the
goal's time window, the start speed, and the least time a point on the route needs to cover
that length from that speed with the bounds (accelerate at most A, brake at most B, never
faster than MAX_SPEED) arriving no faster than the goal's velocity interval allows; also
whether the fastest arrival speed reaches the interval's lower end. Traffic, bends and the
tracker's jerk limit are left out, so a file this calls unreachable is unreachable for any
planner within these bounds; one it calls reachable may still be blocked. Two acceleration
bounds: the tracker's speed-reference bound the planner drives with (PLANNER_CONTROL's
max_accel) and the planner's own law's free acceleration (IDM_ACCEL, which its IDM never
exceeds), with PLANNER_CONTROL's max_decel for braking.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import shapely

from hrl_mujoco.agent.commonroad_planner import PLANNER_CONTROL
from hrl_mujoco.agent.planner_goal import interval
from hrl_mujoco.agent.planner_speed import IDM_ACCEL
from hrl_mujoco.envs.commonroad.planning import MAX_SPEED
from hrl_mujoco.envs.commonroad.reader import read_scenario

TRACKER_ACCEL = PLANNER_CONTROL["max_accel"]  # m/s^2
BRAKE = PLANNER_CONTROL["max_decel"]  # m/s^2


def least_time(length: float, v0: float, accel: float, brake: float, v_max: float,
               v_end_max: float = math.inf) -> float:
    """The least time [s] to cover ``length`` m from ``v0`` m/s, accelerating at most ``accel``,
    braking at most ``brake`` [m/s^2], never above ``v_max``, arriving at most at
    ``v_end_max`` (inf where braking cannot bring the speed down to it in time)."""
    if length <= 0.0:
        return 0.0
    v_end = min(v_end_max, v_max)
    if v0 > v_end and (v0 * v0 - v_end * v_end) / (2.0 * brake) > length:
        return math.inf
    # Accelerate to a peak, then brake to v_end exactly at the end (bang-bang); no braking
    # where full acceleration over the whole length stays at or below v_end.
    free = math.sqrt(v0 * v0 + 2.0 * accel * length)
    if free <= v_end:
        peak, v_end = min(free, v_max), None
    else:
        peak = math.sqrt((length + v0 * v0 / (2.0 * accel) + v_end * v_end / (2.0 * brake))
                         / (1.0 / (2.0 * accel) + 1.0 / (2.0 * brake)))
        peak = max(min(peak, v_max), v0)
    up = max(peak - v0, 0.0) / accel
    d_up = (peak * peak - v0 * v0) / (2.0 * accel)
    down = 0.0 if v_end is None else (peak - v_end) / brake
    d_down = 0.0 if v_end is None else (peak * peak - v_end * v_end) / (2.0 * brake)
    cruise = max(length - d_up - d_down, 0.0) / peak if peak > 0.0 else math.inf
    return up + cruise + down


def window_end(sc) -> float:
    """The end of the goal's (first state's) time window [s from the start]; a state without
    one is open to the episode's last step."""
    steps = interval(getattr(sc.goal.state_list[0], "time_step", None))
    return ((steps[1] if steps else sc.last_time_step) - sc.start.time_step) * sc.dt


def route_length(row: dict, sc) -> float:
    """The record's route length [m] to the goal area; where the route reaches no goal
    lanelet (no route length), the straight distance from the start to the goal's area, a
    lower bound on any path's."""
    if row["route_length_m"]:
        return float(row["route_length_m"])
    return float(sc.goal_areas[0].distance(shapely.Point(sc.start.x, sc.start.y)))


def reachability(row: dict, sc, accel: float) -> tuple[float, str]:
    """(the least time [s] to the goal area, the verdict) of one record and its scenario
    with ``accel``."""
    state = sc.goal.state_list[0]
    length, v0 = route_length(row, sc), float(row["start_speed"])
    speed = interval(getattr(state, "velocity", None))
    t = least_time(length, v0, accel, BRAKE, MAX_SPEED, speed[1] if speed else math.inf)
    fastest = min(math.sqrt(v0 * v0 + 2.0 * accel * length), MAX_SPEED)
    if speed and fastest < speed[0]:
        return t, "velocity interval out of reach"
    if t > window_end(sc) + 1e-9:
        return t, "window ends first"
    return t, "reachable"


def table(rows: list[dict]) -> str:
    out = [("| file | route to goal area [m] | start speed [m/s] | window ends [s] | "
           f"least time at {TRACKER_ACCEL:g} m/s^2 [s] | verdict | "
           f"least time at {IDM_ACCEL:g} m/s^2 [s] | verdict |"),
           "| --- | ---: | ---: | ---: | ---: | --- | ---: | --- |"]
    counts: dict[float, dict[str, int]] = {TRACKER_ACCEL: {}, IDM_ACCEL: {}}
    for r in sorted(rows, key=lambda r: r["scenario_id"]):
        sc = read_scenario(r["file"])
        if len(sc.goal.state_list) != 1:
            raise SystemExit(f"{r['scenario_id']}: a goal of {len(sc.goal.state_list)} states; "
                             "this bound reads one")
        cells = []
        for accel in (TRACKER_ACCEL, IDM_ACCEL):
            t, verdict = reachability(r, sc, accel)
            counts[accel][verdict] = counts[accel].get(verdict, 0) + 1
            cells += [f"{t:.1f}", verdict]
        length = f"{route_length(r, sc):.1f}" + ("" if r["route_length_m"] else " (straight)")
        out.append(f"| {r['scenario_id']} | {length} | {float(r['start_speed']):.1f} | "
                   f"{window_end(sc):.1f} | " + " | ".join(cells) + " |")
    summary = []
    for accel, c in counts.items():
        items = ", ".join(f"{v} {k}" for k, v in sorted(c.items(), key=lambda kv: -kv[1]))
        summary.append(f"- at {accel:g} m/s^2 up, {BRAKE:g} m/s^2 down, at most "
                       f"{MAX_SPEED:g} m/s: {items}")
    return "\n".join(summary) + "\n\n" + "\n".join(out) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", help="a benchmark run's records.csv")
    parser.add_argument("--dynamics", default="mujoco")
    parser.add_argument("--traffic", default="replay")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    with open(a.records) as f:
        rows = [r for r in csv.DictReader(f) if r["dynamics"] == a.dynamics
                and r["traffic"] == a.traffic and r["termination"] == "timeout"]
    text = (f"# Can the timeouts reach the goal at all? ({Path(a.records).parent.name}, "
            f"{a.dynamics}, {a.traffic} traffic: {len(rows)} timeouts)\n\n"
            "From `benchmarks/goal_reachability.py` (its docstring has the bound): the least "
            "time a point on the route needs to reach the goal area from the start speed "
            "within the acceleration, braking and speed bounds, arriving inside the goal's "
            "velocity interval, against the end of the goal's time window. Traffic, bends "
            "and the jerk limit are left out: \"window ends first\" and \"velocity interval "
            "out of reach\" are files no planner within these bounds finishes.\n\n"
            + table(rows))
    Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
