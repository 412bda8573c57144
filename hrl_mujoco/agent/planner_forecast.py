"""The forecast of the PDM planner (commonroad_planner.py): a proposal driven a few seconds ahead
on a kinematic point model along its lane, against the recorded vehicles (planner_traffic.py).

The ego's speed follows the planner's car-following law (planner_speed.py: IDM towards the
proposal's target speed behind the forecast leader, capped by the lane's bends, within the
tracker's acceleration bounds), the same law the env's tracker is given once the proposal is
chosen. Its offset from the lane's centre line is the proposal's path (the LanePath the
tracker is given).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrl_mujoco.agent.bend_lattice import centre_curvature
from hrl_mujoco.agent.planner_speed import IDM_ACCEL, IDM_DECEL, follow_accel
from hrl_mujoco.agent.planner_traffic import LaneTraffic, Traffic, leader
from hrl_mujoco.controllers.tracking import LanePath, jerk_limited
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.planning import MAX_SPEED
from hrl_mujoco.eval.planner_score import CollisionGeometry

HORIZON = 4.0  # s, the forecast's length (PDM-Closed's)
FORECAST_DT = 0.2  # s, its step


def forecast_times() -> np.ndarray:
    return np.arange(round(HORIZON / FORECAST_DT) + 1) * FORECAST_DT


@dataclass
class Motion:
    """A proposal's forecast: the ego's arc length, offset and speed along its lane at the
    forecast's times, its world pose, the smallest time to collision [s] to its leader, and
    whether at its end the ego can still stop behind that leader (``stops_behind``: both
    braking at IDM_DECEL from their speeds then; the horizon is short for that braking)."""

    s: np.ndarray
    d: np.ndarray
    speed: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    min_ttc: float
    stops_behind: bool


def forecast(lane: Polyline, cars: LaneTraffic, times: np.ndarray, s0: float, d0: float,
             speed: float, target: float, path: LanePath,
             half_extents: tuple[float, float], accel_bounds: tuple[float, float],
             accel: float = 0.0, max_jerk: float = math.inf,
             free_accel: float = IDM_ACCEL, emergency_jerk: float | None = None,
             rear_axle: float = 0.0) -> Motion:
    """The ego's forecast on ``lane`` from (s0, d0) with the speed reference at ``speed`` and
    ``accel``, by the car-following law towards ``target`` [m/s], its acceleration changing
    by at most ``max_jerk`` [m/s^3] (the speed reference's jerk limit; into harder braking
    ``emergency_jerk`` where given: an emergency stop's), IDM's free-road
    acceleration ``free_accel``, its offset on ``path`` (the lane's frame) after the first
    sample. The footprint's heading is the path's less the sideslip of a car rolling without
    sliding, atan(``rear_axle`` kappa) at the footprint's centre ``rear_axle`` m ahead of the
    rear axle: in a tight bend the body points out of it (its front corners swing out)."""
    hx, hy = half_extents
    n = len(times)
    s, d, v = np.zeros(n), np.zeros(n), np.zeros(n)
    s[0], d[0], v[0] = s0, d0, speed
    min_ttc = math.inf
    gap, lead_speed = leader(cars, 0, s0, d0, hx, hy)
    for i in range(n):
        if i:
            dt = times[i] - times[i - 1]
            wanted = follow_accel(lane, v[i - 1], target, s[i - 1], gap, lead_speed,
                                  accel_bounds, free_accel)
            a = accel = jerk_limited(wanted, accel, max_jerk * dt,
                                     max(max_jerk, emergency_jerk or 0.0) * dt)
            v[i] = min(max(v[i - 1] + a * dt, 0.0), MAX_SPEED)
            s[i] = s[i - 1] + 0.5 * (v[i - 1] + v[i]) * dt
            d[i] = path.y_at(s[i])
            gap, lead_speed = leader(cars, i, s[i], d[i], hx, hy)
        closing = v[i] - lead_speed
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
    yaw = heading + np.arctan(slope)
    if rear_axle > 0.0:
        # The centre line's curvature over the footprint's centre +- rear_axle, then the
        # path's at the offset d from it.
        kappa = centre_curvature(lane, s, rear_axle)
        yaw -= np.arctan(rear_axle * kappa / np.maximum(1.0 - d * kappa, 0.1))
    stops = gap is None or gap + (lead_speed ** 2 - v[-1] ** 2) / (2.0 * IDM_DECEL) > 0.0
    return Motion(s, d, v, pos[:, 0], pos[:, 1], yaw, min_ttc, stops)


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


def contact_geometry(motion: Motion, traffic: Traffic, contact: tuple[int, int],
                     times: np.ndarray, half_extents: tuple[float, float]) -> CollisionGeometry:
    """The forecast's contact (sample, vehicle) as the score's collision geometry
    (eval/planner_score.py): both poses and speeds at that sample, the vehicle's speed from its
    forecast positions. The ego counts as off its lane (the forecast does not test the lane's
    polygons), so the score's rule finds any side contact the ego's fault."""
    i, j = contact
    k = max(i, 1)
    other_speed = (math.hypot(traffic.x[k, j] - traffic.x[k - 1, j],
                              traffic.y[k, j] - traffic.y[k - 1, j])
                   / max(float(times[k] - times[k - 1]), 1e-9)) if len(times) > 1 else 0.0
    hx, hy = half_extents
    return CollisionGeometry(
        float(motion.x[i]), float(motion.y[i]), float(motion.yaw[i]), float(motion.speed[i]),
        2.0 * hx, 2.0 * hy, float(traffic.x[i, j]), float(traffic.y[i, j]),
        float(traffic.yaw[i, j]), other_speed, float(traffic.length[j]),
        float(traffic.width[j]), False, False)

