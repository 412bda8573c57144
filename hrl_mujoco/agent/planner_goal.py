"""The goal as the PDM planner (commonroad_planner.py) scores it: per goal state, where along a
lane its position lies, its time window in seconds from now and its velocity interval.

A goal state's position becomes an arc-length interval of the lane: the stretch whose centre
line lies in the state's area (sampled every GOAL_SAMPLE m); where the lane's centre line
misses the area (the goal on another lane, or beyond the lane's reach), the projection of the
area's centre, a point, with the distance from the lane there to the area as a standing miss
(a lane beside the goal never counts as inside it). A state without a position holds anywhere. Orientation intervals are
not scored: every proposal drives a same-direction lane, so they cannot tell proposals apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.lanes import Polyline

GOAL_SAMPLE = 0.5  # m, the spacing of the lane's samples tested against a goal area
# A forecast is late (arrives_late: the planner adds its lane's fastest target at the
# tracker's acceleration bound) unless it is inside the goal's stretch this long before the
# window ends (where the window is that long): the car lags its forecast, and a decision
# late by less than a replanning period cannot be made up at the next one. Measured on the
# real part, MuJoCo, against none: 0.5 s (one REPLAN_PERIOD) 2 more goals with replay and 3
# with reactive traffic, 1.0 s 2 more again with replay, the same at-fault collisions
# (docs/planner.md, "Changes measured").
ARRIVAL_MARGIN = 1.0  # s


@dataclass(frozen=True)
class GoalTarget:
    """One goal state on one lane: the arc-length interval [m] (None: anywhere), the time
    window [s from now], the velocity interval [m/s] (None: any) and the lane's distance [m]
    from the goal's area where its centre line misses it (0 where it enters it)."""

    s_range: tuple[float, float] | None
    window: tuple[float, float]
    speed: tuple[float, float] | None
    offside: float = 0.0


def interval(value) -> tuple[float, float] | None:
    """A CommonRoad value (an Interval, a number, or None) as (low, high), or None."""
    if value is None:
        return None
    if hasattr(value, "start"):
        return float(value.start), float(value.end)
    return float(value), float(value)


def goal_targets(env, lane: Polyline, now_step: int) -> list[GoalTarget]:
    """The goal's states on ``lane`` (a LaneNetwork.lane_polyline), windows counted from the
    file's time step ``now_step``; a state without a time interval is open until the episode's
    last time step."""
    sc = env.scenario
    out = []
    for k, state in enumerate(sc.goal.state_list):
        steps = interval(getattr(state, "time_step", None)) or (now_step, sc.last_time_step)
        window = ((steps[0] - now_step) * sc.dt, (steps[1] - now_step) * sc.dt)
        area = sc.goal_areas[k] if sc.goal_areas is not None else None
        s_range, offside = (None, 0.0) if area is None else _lane_stretch(env, lane, k, area)
        out.append(GoalTarget(s_range, window, interval(getattr(state, "velocity", None)),
                              offside))
    return out


def _lane_stretch(env, lane: Polyline, k: int, area
                  ) -> tuple[tuple[float, float], float]:
    """The arc-length interval of ``lane`` inside goal state ``k``'s area and 0, else the
    area centre's projection and the lane's distance there from the area (cached per
    scenario, lane and state)."""
    cache = env.scenario.__dict__.setdefault("_planner_goal_stretch", {})
    key = (lane.lanelet, round(lane.length, 3), k)
    if key not in cache:
        s = np.arange(0.0, lane.length + GOAL_SAMPLE, GOAL_SAMPLE)
        xy = np.stack([np.interp(s, lane.s, lane.points[:, 0]),
                       np.interp(s, lane.s, lane.points[:, 1])], axis=1)
        inside = shapely.contains_xy(area, xy[:, 0], xy[:, 1])
        if inside.any():
            cache[key] = ((float(s[inside][0]), float(s[inside][-1])), 0.0)
        else:
            c = area.centroid
            at = lane.project(c.x, c.y)[0]
            cache[key] = ((at, at), float(area.distance(shapely.Point(*lane.point(at)))))
    return cache[key]


def window_miss(s: np.ndarray, speed: np.ndarray, times: np.ndarray, target: GoalTarget
                ) -> float:
    """How far [m] the forecast misses being inside the goal's stretch during its window: the
    forecast (then its last speed held) at the window's start past the stretch's end
    (early), or at the window's end short of its start (late), plus the lane's standing miss
    beside the goal (``offside``); 0 when inside at some time of the window."""
    if target.s_range is None:
        return 0.0
    lo, hi = target.s_range
    t0, t1 = max(target.window[0], 0.0), max(target.window[1], 0.0)
    at_start, at_end = _position_at(s, speed, times, t0), _position_at(s, speed, times, t1)
    if at_start > hi:
        return at_start - hi + target.offside
    if at_end < lo:
        return lo - at_end + target.offside
    return target.offside


def arrives_late(s: np.ndarray, speed: np.ndarray, times: np.ndarray, target: GoalTarget
                 ) -> bool:
    """Whether the forecast (then its last speed held) is still short of the goal's stretch
    when its time window ends (on the lane itself; a goal without a position or a window
    ahead is never late)."""
    if target.s_range is None or target.offside > 0.0 or target.window[1] <= 0.0:
        return False
    latest = max(target.window[1] - ARRIVAL_MARGIN, target.window[0], 0.0)
    return _position_at(s, speed, times, latest) < target.s_range[0]


def _position_at(s: np.ndarray, speed: np.ndarray, times: np.ndarray, t: float) -> float:
    if t <= times[-1]:
        return float(np.interp(t, times, s))
    return float(s[-1] + speed[-1] * (t - times[-1]))


def speed_miss(s: np.ndarray, speed: np.ndarray, target: GoalTarget, accel: float) -> float:
    """How far [m/s] the speed on reaching the goal misses its velocity interval: at the
    forecast's end, the speed into the interval that ``accel`` reaches over the distance left
    to the goal's stretch (the speed at the forecast's sample inside it, when it gets there)."""
    if target.speed is None:
        return 0.0
    lo, hi = target.speed
    if target.s_range is None:
        v, room = float(speed[-1]), 0.0
    else:
        inside = np.flatnonzero(s >= target.s_range[0])
        v = float(speed[inside[0]] if len(inside) else speed[-1])
        room = 0.0 if len(inside) else max(target.s_range[0] - float(s[-1]), 0.0)
    reach = 2.0 * accel * room
    fastest = math.sqrt(max(v * v + reach, 0.0))
    slowest = math.sqrt(max(v * v - reach, 0.0))
    if slowest > hi:
        return slowest - hi
    if fastest < lo:
        return lo - fastest
    return 0.0


def reached_at(s: np.ndarray, speed: np.ndarray, times: np.ndarray, target: GoalTarget,
               check_times: np.ndarray | None = None) -> int | None:
    """The first sample of the forecast at or after which it is inside the goal state (its
    stretch, on the lane itself, within its time window and its velocity interval), or None:
    the episode ends there, so what the forecast does after it does not count. The goal is
    tested at ``check_times`` [s from now] (the env tests it at the file's time steps; the
    forecast's position and speed interpolated there), default the forecast's own samples: a
    stretch shorter than a sample's travel is then passed over."""
    at = times if check_times is None else check_times[check_times <= times[-1] + 1e-9]
    s_at = s if check_times is None else np.interp(at, times, s)
    v_at = speed if check_times is None else np.interp(at, times, speed)
    inside = (at >= target.window[0] - 1e-9) & (at <= target.window[1] + 1e-9)
    if target.s_range is not None:
        if target.offside > 0.0:
            return None
        inside &= (s_at >= target.s_range[0]) & (s_at <= target.s_range[1])
    if target.speed is not None:
        inside &= (v_at >= target.speed[0]) & (v_at <= target.speed[1])
    hits = np.flatnonzero(inside)
    if not len(hits):
        return None
    return min(int(np.searchsorted(times, at[hits[0]] - 1e-9)), len(times) - 1)
