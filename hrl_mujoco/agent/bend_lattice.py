"""A rigid car's own line through a tight bend: a lattice of the rear axle's arcs.

A lanelet map's centre line can turn through a junction on a radius of 3-5 m into a lane 2.5 m
wide, tighter than a car can steer (its rear axle turns on at least L / tan(steer_max), 3.9 m
for the default car). A car that keeps its centre on that line, or on a line a constant offset
beside it, sweeps a corner out of the road. ``search_line`` looks for a line of its own: a
lattice of arcs driven by the rear axle (the kinematic bicycle, rolling without sliding), the
curvature within a share of the steering limit and changing by at most KAPPA_STEP per
LATTICE_STEP, every footprint corner a margin inside the road (the env's test: every corner
inside the drivable area), the cheapest line by its curvature changes and its offset from the
centre line. ``tight_bends`` finds the bends of a lane where the rolling body on the centre line
leaves the road. benchmarks/bend_lines.py measures with them how far the junction turns of a
set can be driven by a rigid car at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.lanes import Polyline

BEND_CURVATURE = 0.12  # 1/m, radius 8.3 m: the junction turns, not the roads' bends
BEND_LEAD = 10.0  # m before the bend: a line from the centre line starts there
BEND_TAIL = 8.0  # m past the bend: a line is searched up to there
LATTICE_STEP = 0.5  # m of the rear axle's travel per step (corners tested at its middle too)
STEER_SHARE = 0.9  # of the steering limit's curvature: a tracker needs some in hand
KAPPA_STEP = 0.05  # 1/m: the most the rear axle's curvature changes per LATTICE_STEP
KAPPA_CHOICES = (-1.0, -0.5, 0.0, 0.5, 1.0)  # times KAPPA_STEP: a lattice node's successors
DENSE = 5  # a line's points per LATTICE_STEP
MAX_NODES = 3000  # a lattice layer's nodes, the cheapest kept
CELL = (0.15, 0.15, 0.03)  # m, m, rad: nodes in one cell (and of one curvature) are one node
OFFSET_COST = 0.2  # per m^2 of the footprint centre's offset and step, against 1 per KAPPA_STEP^2


@dataclass(frozen=True)
class Vehicle:
    """What the lattice needs of the ego: the footprint centre's distance ahead of the rear
    axle ``b``, the half extents of its footprint and the rear axle's tightest curvature."""

    b: float
    half_length: float
    half_width: float
    max_curvature: float

    @classmethod
    def of(cls, params, half_extents: tuple[float, float], share: float = STEER_SHARE
           ) -> Vehicle:
        """The vehicle ``params`` (VehicleParams) with its footprint's ``half_extents``, its
        curvature limited to ``share`` of the steering limit's."""
        wheelbase = params.a + params.b
        return cls(params.b, half_extents[0], half_extents[1],
                   share * math.tan(params.steer_max) / wheelbase)


def centre_curvature(lane: Polyline, s: np.ndarray, b: float) -> np.ndarray:
    """The centre line's curvature over the footprint's centre +- b (a map's vertex curvature
    spikes at kinks): the measure of a bend's tightness here and in the forecast."""
    turn = lane.headings(s + b) - lane.headings(s - b)
    return np.angle(np.exp(1j * turn)) / (2.0 * b)


def corners_inside(road, x, y, heading, car: Vehicle) -> np.ndarray:
    """Per rear-axle pose, whether all four footprint corners lie in ``road``."""
    c, s = np.cos(heading), np.sin(heading)
    inside = np.ones(np.shape(x), dtype=bool)
    for fx in (car.b + car.half_length, car.b - car.half_length):
        for fy in (car.half_width, -car.half_width):
            inside &= shapely.contains_xy(road, x + fx * c - fy * s, y + fx * s + fy * c)
    return inside


def body_leaves_road(lane: Polyline, road, s: np.ndarray, car: Vehicle, offset: float = 0.0
                     ) -> bool:
    """Whether the rolling body, its centre on the centre line (or ``offset`` m to its left),
    puts a corner off ``road`` at ``s``: turned out of the bend by atan(b kappa), kappa the
    centre line's taken to the offset (the planner forecast's footprint)."""
    kappa = centre_curvature(lane, s, car.b)
    lane_heading = lane.headings(s)
    heading = lane_heading - np.arctan(car.b * kappa / np.maximum(1.0 - offset * kappa, 0.1))
    x = (np.interp(s, lane.s, lane.points[:, 0]) - offset * np.sin(lane_heading)
         - car.b * np.cos(heading))
    y = (np.interp(s, lane.s, lane.points[:, 1]) + offset * np.cos(lane_heading)
         - car.b * np.sin(heading))
    return not bool(corners_inside(road, x, y, heading, car).all())


def tight_bends(lane: Polyline, road, car: Vehicle, s_from: float, s_to: float
                ) -> list[tuple[float, float]]:
    """The arc-length intervals of ``lane`` between ``s_from`` and ``s_to`` whose curvature
    exceeds BEND_CURVATURE and where the rolling body on the centre line leaves the road
    (bends less than BEND_LEAD + BEND_TAIL apart are one)."""
    s = np.arange(max(s_from, 0.0), min(s_to, lane.length), LATTICE_STEP)
    if not len(s):
        return []
    tight = np.flatnonzero(np.abs(centre_curvature(lane, s, car.b)) > BEND_CURVATURE)
    if not len(tight):
        return []
    gap = round((BEND_LEAD + BEND_TAIL) / LATTICE_STEP)
    groups = np.split(tight, np.flatnonzero(np.diff(tight) > gap) + 1)
    out = []
    for g in groups:
        lo, hi = float(s[g[0]]), float(s[g[-1]])
        if body_leaves_road(lane, road, np.arange(lo, hi + 1e-9, LATTICE_STEP), car):
            out.append((lo, hi))
    return out


def search_line(lane: Polyline, road, car: Vehicle, start: tuple[float, float, float, float],
                s_b: float, margin: float, kappa_step: float = KAPPA_STEP
                ) -> np.ndarray | None:
    """The cheapest lattice line from ``start`` (the footprint centre's x, y,
    the body's heading and the rear axle's curvature; the curvature changing by at most
    ``kappa_step`` per LATTICE_STEP) until the footprint centre passes
    ``s_b`` on ``lane``, every corner at least ``margin`` inside ``road`` after the start,
    as ``_dense`` gives it; None where no line gets through."""
    inner = road.buffer(-margin) if margin > 0.0 else road
    cx, cy, heading0, kappa0 = start
    x = np.array([cx - car.b * math.cos(heading0)])
    y = np.array([cy - car.b * math.sin(heading0)])
    th, cost = np.array([heading0]), np.zeros(1)
    kappa = np.array([float(np.clip(kappa0, -car.max_curvature, car.max_curvature))])
    s_a = lane.project(cx, cy)[0]
    layers: list[tuple[np.ndarray, ...]] = []  # (rear axle x, y, heading, curvature, parent)
    parent = np.array([-1])
    turns = np.array(KAPPA_CHOICES) * kappa_step
    for _ in range(int(1.6 * (s_b - s_a) / LATTICE_STEP) + 10):
        centre_x, centre_y = x + car.b * np.cos(th), y + car.b * np.sin(th)
        layers.append((x, y, th, kappa, parent))
        along, across = lane.project_many(np.stack([centre_x, centre_y], axis=1))
        done = np.flatnonzero(along >= s_b)
        if len(done):
            return _dense(_backtrack(layers, int(done[np.argmin(cost[done])])), car)
        # Every node's successors: its curvature changed by each of ``turns``.
        n = len(x)
        k_next = np.clip(np.repeat(kappa, len(turns)) + np.tile(turns, n),
                         -car.max_curvature, car.max_curvature)
        x, y, th = (np.repeat(v, len(turns)) for v in (x, y, th))
        cost = (np.repeat(cost + OFFSET_COST * across ** 2, len(turns))
                + ((k_next - np.repeat(kappa, len(turns))) / kappa_step) ** 2)
        parent = np.repeat(np.arange(n), len(turns))
        ok = np.ones(len(x), dtype=bool)
        for _half in range(2):
            x, y, th = _arc(x, y, th, k_next, 0.5 * LATTICE_STEP)
            ok &= corners_inside(inner, x, y, th, car)
        x, y, th, kappa, cost, parent = (v[ok] for v in (x, y, th, k_next, cost, parent))
        if not len(x):
            return None
        # One node per cell: the cheapest; then at most MAX_NODES, the cheapest.
        order = np.argsort(cost, kind="stable")
        key = np.stack([np.round(x / CELL[0]), np.round(y / CELL[1]), np.round(th / CELL[2]),
                        np.round(kappa / (0.5 * kappa_step))], axis=1)[order]
        _, first = np.unique(key, axis=0, return_index=True)
        keep = order[np.sort(first)][:MAX_NODES]
        x, y, th, kappa, cost, parent = (v[keep] for v in (x, y, th, kappa, cost, parent))
    return None


def _arc(x, y, th, kappa, ds):
    """The rear axle's pose after ``ds`` m on arcs of curvature ``kappa``."""
    straight = np.abs(kappa) < 1e-9
    safe = np.where(straight, 1.0, kappa)
    th2 = th + kappa * ds
    x2 = np.where(straight, x + ds * np.cos(th), x + (np.sin(th2) - np.sin(th)) / safe)
    y2 = np.where(straight, y + ds * np.sin(th), y - (np.cos(th2) - np.cos(th)) / safe)
    return x2, y2, th2


def _backtrack(layers, node: int) -> np.ndarray:
    """The rear axle's poses and curvatures (N x 4) of the lattice's nodes up to ``node``."""
    poses = []
    for x, y, th, kappa, parent in reversed(layers):
        poses.append((x[node], y[node], th[node], kappa[node]))
        node = int(parent[node])
    return np.array(poses[::-1])


def _dense(poses: np.ndarray, car: Vehicle) -> np.ndarray:
    """The line (N x 4: the footprint centre's x, y, the body's heading, the rear axle's
    curvature) every LATTICE_STEP / DENSE of the arcs between the lattice's ``poses`` (each
    arc at its end node's curvature): dense enough that a polyline through the points turns
    by at most a degree per segment on the tightest arcs."""
    x, y, th = poses[:-1, 0], poses[:-1, 1], poses[:-1, 2]
    rows = [poses[:1, :3]]
    for _k in range(DENSE):
        x, y, th = _arc(x, y, th, poses[1:, 3], LATTICE_STEP / DENSE)
        rows.append(np.stack([x, y, th], axis=1))
    # Interleave: arc i's DENSE points follow node i.
    rear = np.concatenate([rows[0], np.stack(rows[1:], axis=1).reshape(-1, 3)])
    kappa = np.concatenate([poses[:1, 3], np.repeat(poses[1:, 3], DENSE)])
    return np.stack([rear[:, 0] + car.b * np.cos(rear[:, 2]),
                     rear[:, 1] + car.b * np.sin(rear[:, 2]), rear[:, 2], kappa], axis=1)
