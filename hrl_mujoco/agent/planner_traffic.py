"""The recorded vehicles as the PDM planner (commonroad_planner.py) sees them: those near the
ego at the forecast's times, in a lane's frame, and the leader in the ego's corridor.

The other vehicles move as the env replays them: their recorded trajectories (the env's
``physics.replay``, the poses it writes at every physics step), read at the forecast's times
(with reactive traffic, the rows the traffic has written, its recording beyond them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrl_mujoco.envs.commonroad.lanes import Polyline

LATERAL_MARGIN = 0.3  # m: a vehicle this close beside the ego's corridor counts as its leader
NEAR_RANGE = 150.0  # m: vehicles farther from the ego now are left out of the forecast


@dataclass
class Traffic:
    """The recorded vehicles near the ego at the forecast's times: world poses (T, N) and
    footprints (N), T = the forecast's sample count (time 0 first)."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    present: np.ndarray
    length: np.ndarray
    width: np.ndarray


def recorded_traffic(env, ego, times: np.ndarray) -> Traffic:
    """The replayed obstacles within NEAR_RANGE of the ego, at ``times`` [s from now]: the
    replay's rows at those times (its last row past its end, as the env keeps it)."""
    phys = env.physics
    r = phys.replay
    dt = env.config.vehicle.physics_dt
    rows = np.minimum(phys.step_index + np.round(times / dt).astype(int), r.steps - 1)
    now = min(phys.step_index, r.steps - 1)
    near = np.flatnonzero(r.present[now] & (np.hypot(r.x[now] - ego.x, r.y[now] - ego.y)
                                            < NEAR_RANGE))
    obstacles = env.scenario.obstacles
    return Traffic(r.x[rows][:, near], r.y[rows][:, near], r.yaw[rows][:, near],
                   r.present[rows][:, near], np.array([obstacles[j].length for j in near]),
                   np.array([obstacles[j].width for j in near]))


@dataclass
class LaneTraffic:
    """The vehicles of ``Traffic`` in one lane's frame: arc length, offset, speed along the
    lane (T, N)."""

    s: np.ndarray
    d: np.ndarray
    along: np.ndarray
    present: np.ndarray
    length: np.ndarray
    width: np.ndarray
    same_direction: np.ndarray  # heading within 90 degrees of the lane's there


def in_lane_frame(traffic: Traffic, lane: Polyline, times: np.ndarray) -> LaneTraffic:
    t_n, n = traffic.x.shape
    if n == 0:
        empty = np.zeros((t_n, 0))
        return LaneTraffic(empty, empty, empty, empty.astype(bool), traffic.length,
                           traffic.width, empty.astype(bool))
    xy = np.stack([traffic.x.ravel(), traffic.y.ravel()], axis=1)
    s, d = lane.project_many(xy)
    s, d = s.reshape(t_n, n), d.reshape(t_n, n)
    along = np.gradient(s, times, axis=0) if t_n > 1 else np.zeros_like(s)
    along[~traffic.present] = 0.0
    same = np.cos(traffic.yaw - lane.headings(s.ravel()).reshape(t_n, n)) > 0.0
    return LaneTraffic(s, d, along, traffic.present, traffic.length, traffic.width, same)



def leader(cars: LaneTraffic, i: int, s: float, d: float, hx: float, hy: float) -> tuple[float | None, float]:
    """(bumper gap [m], the leader's speed along the lane [m/s]) of the nearest vehicle of
    ``cars`` ahead in the ego's corridor at sample ``i`` that
    drives the lane's way (None, 0 without one): an oncoming vehicle that projects into the
    corridor in a bend is no leader (the contact test judges it)."""
    if cars.s.shape[1] == 0:
        return None, 0.0
    rel = cars.s[i] - s
    beside = np.abs(cars.d[i] - d) < 0.5 * cars.width + hy + LATERAL_MARGIN
    ahead = cars.present[i] & cars.same_direction[i] & beside & (rel > 0.0)
    if not ahead.any():
        return None, 0.0
    j = np.flatnonzero(ahead)[np.argmin(rel[ahead])]
    return float(rel[j] - 0.5 * cars.length[j] - hx), float(cars.along[i, j])
