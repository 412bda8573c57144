"""The forecast of the PDM planner (commonroad_planner.py): a proposal driven a few seconds ahead
on a kinematic point model along its lane, against the recorded vehicles.

The other vehicles move as the env replays them: their recorded trajectories (the env's
``physics.replay``, the poses it writes at every physics step), read at the forecast's times.
The ego follows the lane's centre line (a lane change blends its offset to the target lane's
centre over the change's length) at a speed that models the env's speed reference: during the
decision's own step, the first-order approach to the choice's target speed within the
controller's acceleration bounds (SpeedReference); after it, an IDM towards the same target
speed behind the lane's forecast leader, within what the action space can ask for (about
2 m/s per second either way: FOLLOW_CHOICES over FOLLOW_TIME).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrl_mujoco.controllers.tracking import SpeedReference
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.planning import FOLLOW_CHOICES, FOLLOW_TIME, MAX_SPEED

HORIZON = 4.0  # s, the forecast's length (PDM-Closed's)
FORECAST_DT = 0.2  # s, its step
# IDM (Treiber et al.) of the forecast's continuation: desired time gap, jam distance,
# comfortable acceleration and deceleration.
TIME_GAP = 1.0  # s
JAM_GAP = 2.0  # m
IDM_ACCEL = 1.5  # m/s^2
IDM_DECEL = 2.0  # m/s^2
# The strongest speed change the actions reach in a row of decisions (2 m/s per 1 s step).
ACTION_ACCEL = abs(FOLLOW_CHOICES[0]) / FOLLOW_TIME  # m/s^2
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


def forecast_times() -> np.ndarray:
    return np.arange(round(HORIZON / FORECAST_DT) + 1) * FORECAST_DT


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


@dataclass
class Motion:
    """A proposal's forecast: the ego's arc length, offset and speed along its lane at the
    forecast's times, its world pose, the smallest time to collision [s] to its leader, and
    whether at its end the ego can still stop behind that leader (``stops_behind``: both
    braking at ACTION_ACCEL from their speeds then; the horizon is short for that braking)."""

    s: np.ndarray
    d: np.ndarray
    speed: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    min_ttc: float
    stops_behind: bool


def idm_accel(speed: float, desired: float, gap: float | None, closing: float) -> float:
    free = IDM_ACCEL * (1.0 - (speed / max(desired, 0.1)) ** 4)
    if gap is None:
        return free
    s_star = JAM_GAP + speed * TIME_GAP + speed * closing / (2.0 * math.sqrt(IDM_ACCEL * IDM_DECEL))
    return free - IDM_ACCEL * (max(s_star, 0.0) / max(gap, 0.1)) ** 2


def drive(lane: Polyline, cars: LaneTraffic, times: np.ndarray, s0: float, d0: float,
          speed_ref: float, target: float, committed: float, change_length: float,
          half_extents: tuple[float, float], accel_bounds: tuple[float, float]) -> Motion:
    """The ego's forecast on ``lane`` from (s0, d0) with the speed reference at ``speed_ref``:
    towards ``target`` [m/s] through the speed reference for the first ``committed`` seconds,
    by IDM behind the forecast leader after; its offset blended to 0 over ``change_length`` m
    (0: it keeps d0, lane following)."""
    hx, hy = half_extents
    ref = SpeedReference(*accel_bounds, FORECAST_DT)
    ref.reset(speed_ref)
    n = len(times)
    s, d, v = np.zeros(n), np.zeros(n), np.zeros(n)
    s[0], d[0], v[0] = s0, d0, speed_ref
    min_ttc = math.inf
    gap, closing = None, 0.0  # to the leader at the previous sample
    for i in range(n):
        if i:
            if times[i - 1] < committed - 1e-9:
                v[i] = ref(target)
            else:
                a = idm_accel(v[i - 1], target, gap, closing)
                a = min(max(a, -ACTION_ACCEL), ACTION_ACCEL, accel_bounds[0])
                v[i] = min(max(v[i - 1] + a * FORECAST_DT, 0.0), MAX_SPEED)
                ref.reset(v[i])
            s[i] = s[i - 1] + 0.5 * (v[i - 1] + v[i]) * FORECAST_DT
            d[i] = d0 * _blend_left(s[i] - s0, change_length)
        gap, closing = _leader(cars, i, s[i], d[i], v[i], hx, hy)
        if gap is not None and closing > 1e-6:
            min_ttc = min(min_ttc, max(gap, 0.0) / closing)
    heading = lane.headings(s)
    normal = np.stack([-np.sin(heading), np.cos(heading)], axis=1)
    base = np.stack([np.interp(s, lane.s, lane.points[:, 0]),
                     np.interp(s, lane.s, lane.points[:, 1])], axis=1)
    # Beyond the line's ends the centre line goes on straight (Polyline.project's convention).
    for end, sign in ((0, -1.0), (-1, 1.0)):
        over = (s - lane.s[end]) * sign > 0.0
        if over.any():
            base[over] = lane.points[end] + (s[over] - lane.s[end])[:, None] * lane.seg_dir[end]
    pos = base + d[:, None] * normal
    # The heading follows the offset's slope along the lane (none while standing).
    ds, dd = np.diff(s), np.diff(d)
    slope = np.divide(dd, ds, out=np.zeros_like(dd), where=ds > 1e-6)
    slope = np.concatenate([slope, slope[-1:]]) if n > 1 else np.zeros(n)
    stops = gap is None or gap + ((v[-1] - closing) ** 2 - v[-1] ** 2) / (2.0 * ACTION_ACCEL) > 0.0
    return Motion(s, d, v, pos[:, 0], pos[:, 1], heading + np.arctan(slope), min_ttc, stops)


def _blend_left(travelled: float, length: float) -> float:
    """The share of the start offset left after ``travelled`` m of a change over ``length`` m
    (a smooth cosine blend; 1 throughout lane following)."""
    if length <= 0.0:
        return 1.0
    u = min(max(travelled / length, 0.0), 1.0)
    return 0.5 * (1.0 + math.cos(math.pi * u))


def _leader(cars: LaneTraffic, i: int, s: float, d: float, v: float, hx: float, hy: float
            ) -> tuple[float | None, float]:
    """(bumper gap [m], closing speed [m/s]) to the nearest vehicle ahead in the ego's
    corridor at sample ``i`` that drives the lane's way (None, 0 without one): an oncoming
    vehicle that projects into the corridor in a bend is no leader (the contact test
    judges it)."""
    if cars.s.shape[1] == 0:
        return None, 0.0
    rel = cars.s[i] - s
    beside = np.abs(cars.d[i] - d) < 0.5 * cars.width + hy + LATERAL_MARGIN
    ahead = cars.present[i] & cars.same_direction[i] & beside & (rel > 0.0)
    if not ahead.any():
        return None, 0.0
    j = np.flatnonzero(ahead)[np.argmin(rel[ahead])]
    gap = float(rel[j] - 0.5 * cars.length[j] - hx)
    return gap, v - float(cars.along[i, j])


def first_contact(motion: Motion, traffic: Traffic, half_extents: tuple[float, float]
                  ) -> tuple[int, int] | None:
    """(sample, vehicle) of the forecast's first overlap of the ego's footprint with a
    recorded vehicle's, or None: the separating-axis test of two boxes, on the ego's axes and
    on the vehicle's."""
    if traffic.x.shape[1] == 0:
        return None
    hx, hy = half_extents
    c, s = np.cos(motion.yaw)[:, None], np.sin(motion.yaw)[:, None]
    dx, dy = traffic.x - motion.x[:, None], traffic.y - motion.y[:, None]
    along, across = dx * c + dy * s, -dx * s + dy * c
    rel = traffic.yaw - motion.yaw[:, None]
    cr, sr = np.abs(np.cos(rel)), np.abs(np.sin(rel))
    half_l, half_w = 0.5 * traffic.length, 0.5 * traffic.width
    hit = (traffic.present & (np.abs(along) < hx + half_l * cr + half_w * sr)
           & (np.abs(across) < hy + half_l * sr + half_w * cr))
    # The vehicle's axes: the offset between the centres in its frame against its half
    # extents plus the ego's box projected onto them.
    co, so = np.cos(traffic.yaw), np.sin(traffic.yaw)
    along_o, across_o = dx * co + dy * so, -dx * so + dy * co
    hit &= ((np.abs(along_o) < half_l + hx * cr + hy * sr)
            & (np.abs(across_o) < half_w + hx * sr + hy * cr))
    if not hit.any():
        return None
    i, j = np.argwhere(hit)[0]
    return int(i), int(j)


def rear_struck(motion: Motion, traffic: Traffic, contact: tuple[int, int], hx: float) -> bool:
    """Whether the contact's vehicle comes from behind: its centre behind the ego's rear edge
    in the ego's frame (nuPlan counts such a contact as not the ego's fault)."""
    i, j = contact
    dx, dy = traffic.x[i, j] - motion.x[i], traffic.y[i, j] - motion.y[i]
    along = dx * math.cos(motion.yaw[i]) + dy * math.sin(motion.yaw[i])
    return along < -hx

