"""The PDM planner's car-following law (commonroad_planner.py): IDM (Treiber et al.) towards a
proposal's target speed behind the lane's leader, and never faster than the lane's curvature
allows. One law for both: the forecast integrates it (planner_forecast.py) and, once a
proposal is chosen, the env's tracker is given it at every control period (``FollowLaw`` as
the PlannedStep's ``speed_law``), so the car drives what was forecast.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from hrl_mujoco.agent.planner_traffic import in_lane_frame, leader, recorded_traffic
from hrl_mujoco.controllers.tracking import SpeedReference
from hrl_mujoco.envs.commonroad.lanes import Polyline

# IDM: desired time gap, jam distance, free-road acceleration and comfortable deceleration
# (the braking it plans with; the env's max_decel bounds what it may ask for).
TIME_GAP = 0.7  # s: measured on the 258 real files, MuJoCo: 1.0 s reached the goal on 22
#   fewer (replay), 20 fewer (reactive), with the same at-fault collisions (9, 11)
JAM_GAP = 2.0  # m
IDM_ACCEL = 2.0  # m/s^2
IDM_DECEL = 2.0  # m/s^2
# The speed a bend allows: v^2 |kappa| within LATERAL_LIMIT, the curvature taken as its mean
# over CURVE_WINDOW (a lane's vertex curvature is noisy on coarse junction polylines), reached
# by braking at CURVE_DECEL before the bend.
LATERAL_LIMIT = 2.5  # m/s^2: the PID pair tracks within a few dm at this (tight turns)
CURVE_WINDOW = 5.0  # m
CURVE_DECEL = 2.0  # m/s^2
CURVE_SAMPLE = 1.0  # m, the spacing of the allowed-speed profile
LAW_TIMES = np.array([0.0, 0.2])  # s: the leader's speed from its rows now and this far on


def idm_accel(speed: float, desired: float, gap: float | None, closing: float,
              accel: float = IDM_ACCEL) -> float:
    """IDM's acceleration [m/s^2] at ``speed`` towards ``desired`` behind a leader ``gap`` m
    ahead (bumper to bumper; None: a free road) closing at ``closing`` m/s, with free-road
    acceleration ``accel``."""
    free = accel * (1.0 - (speed / max(desired, 0.1)) ** 4)
    if gap is None:
        return free
    s_star = JAM_GAP + speed * TIME_GAP + speed * closing / (2.0 * math.sqrt(accel * IDM_DECEL))
    return free - accel * (max(s_star, 0.0) / max(gap, 0.1)) ** 2


def allowed_speeds(lane: Polyline) -> tuple[np.ndarray, np.ndarray]:
    """(arc lengths [m], the highest speed there [m/s]) of the lane: its bends' speeds, each
    approached by braking at CURVE_DECEL (cached on the polyline)."""
    cached = lane.__dict__.get("_allowed_speeds")
    if cached is not None:
        return cached
    s = np.arange(0.0, lane.length + CURVE_SAMPLE, CURVE_SAMPLE)
    kappa = np.abs(np.interp(s, lane.s, lane.kappa))
    width = max(1, round(CURVE_WINDOW / CURVE_SAMPLE))
    mean = np.convolve(kappa, np.ones(width) / width, mode="same")
    v = np.sqrt(LATERAL_LIMIT / np.maximum(mean, 1e-4))
    for i in range(len(v) - 2, -1, -1):  # brake in time for the next bend
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * CURVE_DECEL * CURVE_SAMPLE))
    lane.__dict__["_allowed_speeds"] = (s, v)
    return s, v


def allowed_speed(lane: Polyline, s: float) -> float:
    grid, v = allowed_speeds(lane)
    return float(np.interp(s, grid, v))


def follow_accel(lane: Polyline, speed: float, target: float, s: float, gap: float | None,
                 lead_speed: float, accel_bounds: tuple[float, float],
                 free_accel: float = IDM_ACCEL) -> float:
    """The law's acceleration [m/s^2]: IDM (free-road acceleration ``free_accel``) towards
    the target speed capped by the bend ahead, within the tracker's (max_accel, max_decel)."""
    desired = min(target, allowed_speed(lane, s))
    a = idm_accel(speed, desired, gap, speed - lead_speed, free_accel)
    return min(max(a, -accel_bounds[1]), accel_bounds[0])


@dataclass
class FollowLaw:
    """The chosen proposal's speed law for the env's tracker (PlannedStep.speed_law): at each
    control period, the target speed that makes the speed reference accelerate at the law's
    acceleration behind the leader seen now in the recorded traffic."""

    lane: Polyline
    target: float  # m/s
    accel_bounds: tuple[float, float]  # the tracker's (max_accel, max_decel)
    free_accel: float = IDM_ACCEL  # m/s^2, IDM's free-road acceleration

    def __post_init__(self):
        self.lane = copy.copy(self.lane)  # its own projection hint beside the env's

    def __call__(self, env, ego) -> float:
        ref = float(env.tracker.speed_ref.value)
        s, d = self.lane.project(ego.x, ego.y)
        cars = in_lane_frame(recorded_traffic(env, ego, LAW_TIMES), self.lane, LAW_TIMES)
        hx, hy = env.physics.ego_half_extents
        gap, lead_speed = leader(cars, 0, s, d, hx, hy)
        a = follow_accel(self.lane, ref, self.target, s, gap, lead_speed, self.accel_bounds,
                         self.free_accel)
        return max(ref + a * SpeedReference.SETTLE_TIME, 0.0)
