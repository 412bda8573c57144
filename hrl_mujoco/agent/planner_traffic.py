"""The recorded vehicles as the PDM planner (commonroad_planner.py) sees them: those near the
ego at the forecast's times, in a lane's frame, and the leader in the ego's corridor.

The other vehicles move as the env replays them: their recorded trajectories (the env's
``physics.replay``, the poses it writes at every physics step), read at the forecast's times.
With reactive traffic the rows ahead of now are still the recording: a vehicle the ego holds
back is behind its recorded schedule, and its next row would jump to where the recording has
it; such a vehicle is forecast along its recorded trajectory from the point it has reached,
late by as much as it is behind (``_on_schedule``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.sim.road_network import sample_trajectory

LATERAL_MARGIN = 0.3  # m: a vehicle this close beside the ego's corridor counts as its leader
NEAR_RANGE = 150.0  # m: vehicles farther from the ego now are left out of the forecast
# A vehicle whose next row lies farther than this from its row now is off its recorded
# schedule (reactive traffic held it back; a recorded vehicle moves a few cm per physics step).
# Forecasting those from where they are, measured on the real part, MuJoCo, reactive traffic:
# 1 more goal, 1 fewer at-fault collision, 4 fewer off-road endings (replay unchanged).
SCHEDULE_JUMP = 0.5  # m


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
    x, y, yaw, present = (a[rows][:, near] for a in (r.x, r.y, r.yaw, r.present))
    ahead = min(now + 1, r.steps - 1)
    jumps = np.hypot(r.x[ahead, near] - r.x[now, near], r.y[ahead, near] - r.y[now, near])
    for c in np.flatnonzero(jumps > SCHEDULE_JUMP):
        o = obstacles[near[c]]
        if not o.static and len(o.times) > 1:
            x[:, c], y[:, c], yaw[:, c], present[:, c] = _on_schedule(
                o, float(r.x[now, near[c]]), float(r.y[now, near[c]]), now * dt, times)
    return Traffic(x, y, yaw, present, np.array([obstacles[j].length for j in near]),
                   np.array([obstacles[j].width for j in near]))


def _on_schedule(o, x: float, y: float, t_now: float, times: np.ndarray):
    """A recorded obstacle's poses at ``times`` [s from now] (x, y, yaw, present) where it is
    at (x, y) now, behind its recording: its recorded trajectory from the recorded time at
    which it was nearest that point (no later than now), the delay held."""
    upto = max(int(np.searchsorted(o.times, t_now, side="right")), 1)
    d2 = (o.x[:upto] - x) ** 2 + (o.y[:upto] - y) ** 2
    i = int(np.argmin(d2))
    tau = float(o.times[i])
    for a, b in ((i - 1, i), (i, i + 1)):  # the nearest point on the segments beside it
        if 0 <= a and b < len(o.times):
            sx, sy = o.x[b] - o.x[a], o.y[b] - o.y[a]
            seg = sx * sx + sy * sy
            if seg > 1e-9:
                f = ((x - o.x[a]) * sx + (y - o.y[a]) * sy) / seg
                if 0.0 <= f <= 1.0:
                    tau = float(o.times[a] + f * (o.times[b] - o.times[a]))
                    break
    return sample_trajectory(o.times, o.x, o.y, o.yaw, min(tau, t_now) + times)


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
