"""The recorded vehicles of a road network scene, as pose tables the physics reads
(``ObstacleReplay``, hrl_mujoco/sim/road_network.py), in two modes behind one interface
(``RecordedTraffic``, hrl_mujoco/sim/interface.py):

- ``ReplayTraffic``: every vehicle replays its recording, whatever the ego does.
- ``ReactiveTraffic``: every vehicle keeps its recorded path and appearance time, and follows its
  recording until a leader that is not in the recording (the ego, or a vehicle the ego held
  back) makes nuPlan's IDM brake harder than the recording does; it then drives its path with
  IDM towards its recorded speed until it is back on its recorded schedule, and snaps to the
  recording again. docs/reactive-traffic.md states the model, its parameters and the rule.

The recorded obstacles come in as plain records (``RecordedTrack``: the reader's
``RecordedObstacle`` is one); nothing here reads a file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hrl_mujoco.sim.road_network import ObstacleReplay, sample_trajectory

# m, half a 3.5 m lane: an object whose centre is nearer than this to a vehicle's path ahead
# (and whose heading is within 90 degrees of the path's) is on that path.
ON_PATH_HALF_WIDTH = 1.75
# m, a recorded point nearer than this to the previous one adds nothing to the path's shape (a
# standing vehicle records the same point again); the path keeps its arc length.
MIN_PATH_STEP = 1e-6
# m, between two vehicles' paths in the one arc-length table that interpolates all of them.
_PATH_SPACING = 1.0
# Segments per piece of a path: a point projects onto the pieces near it only.
PIECE = 8
# CommonRoad obstacle types that replay whatever happens, as nuPlan keeps pedestrians and
# bicycles open loop (its IDM agents are the vehicles).
OPEN_LOOP_KINDS = frozenset({"pedestrian", "bicycle"})


class RecordedTrack(Protocol):
    """A recorded obstacle: footprint [m] and states at ``times`` [s from the start]."""

    kind: str  # CommonRoad's obstacle type ('car', 'truck', 'pedestrian', ...)
    length: float
    width: float
    static: bool
    times: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray


@dataclass(frozen=True)
class EgoFootprint:
    """The ego as the traffic sees it: centre [m], heading [rad], speed [m/s], half extents [m]."""

    x: float
    y: float
    yaw: float
    speed: float
    half_length: float
    half_width: float


@dataclass(frozen=True)
class IDMParams:
    """The Intelligent Driver Model's parameters; the defaults are nuPlan's IDM agents'
    (nuplan-devkit, config/simulation/observation/idm_agents_observation.yaml), the desired
    speed excepted: here it is the vehicle's recorded speed."""

    min_gap: float = 1.0  # m, s0, the bumper gap at standstill
    headway_time: float = 1.5  # s, T, the desired time gap to the leader
    accel_max: float = 1.0  # m/s^2, a, the largest acceleration
    decel_max: float = 2.0  # m/s^2, b, the comfortable deceleration and the braking cap
    exponent: float = 4.0  # delta, the free-road acceleration exponent
    # m/s, the least desired speed: IDM's free-road term divides by it, and a vehicle behind its
    # schedule while its recording stands creeps up to its recorded place at this speed.
    min_desired_speed: float = 1.0

    def __post_init__(self) -> None:
        for name in ("min_gap", "headway_time", "accel_max", "decel_max", "exponent",
                     "min_desired_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"IDMParams.{name} must be a positive number, got {value}")


@dataclass(frozen=True)
class IDMDrivers:
    """IDM parameters per vehicle (arrays over a ReactiveTraffic's paths, in their order): s0,
    T, a and b each the vehicle's own, the exponent and the least desired speed shared (an
    episode's drivers: ReactiveTraffic.set_drivers)."""

    min_gap: np.ndarray  # m
    headway_time: np.ndarray  # s
    accel_max: np.ndarray  # m/s^2
    decel_max: np.ndarray  # m/s^2
    exponent: float
    min_desired_speed: float  # m/s

    @classmethod
    def scaled(cls, base: IDMParams, factors: np.ndarray) -> IDMDrivers:
        """``base``'s s0, T, a and b times ``factors`` (paths x 4, each > 0, in that order)."""
        factors = np.asarray(factors, dtype=float)
        if factors.ndim != 2 or factors.shape[1] != 4 or not (factors > 0.0).all():
            raise ValueError("IDM driver factors must be a (paths, 4) array of positive numbers")
        return cls(base.min_gap * factors[:, 0], base.headway_time * factors[:, 1],
                   base.accel_max * factors[:, 2], base.decel_max * factors[:, 3],
                   base.exponent, base.min_desired_speed)

    def of(self, paths: np.ndarray) -> IDMDrivers:
        """The drivers of ``paths`` (indices), in that order."""
        return IDMDrivers(self.min_gap[paths], self.headway_time[paths], self.accel_max[paths],
                          self.decel_max[paths], self.exponent, self.min_desired_speed)


def idm_acceleration(p: IDMParams | IDMDrivers, v: np.ndarray, v0: np.ndarray, gap: np.ndarray,
                     v_lead: np.ndarray) -> np.ndarray:
    """IDM's acceleration [m/s^2] (``p``: one driver's parameters, or each vehicle's) at
    speed ``v`` towards desired speed ``v0`` behind a leader
    ``gap`` m ahead (bumper to bumper; inf for none) at ``v_lead`` [m/s], clipped to
    [-decel_max, accel_max] as nuPlan does. The desired gap's dynamic part is floored at 0
    (Treiber's form): a leader pulling away never makes the vehicle brake."""
    dynamic = v * p.headway_time + v * (v - v_lead) / (2.0 * np.sqrt(p.accel_max * p.decel_max))
    desired_gap = p.min_gap + np.maximum(dynamic, 0.0)
    # nuPlan's clamp: a gap under s0 counts as s0 (no division by zero, full braking).
    gap = np.maximum(gap, p.min_gap)
    a = p.accel_max * (1.0 - (v / v0) ** p.exponent - (desired_gap / gap) ** 2)
    return np.clip(a, -p.decel_max, p.accel_max)


def replay_rows(obstacles: Sequence[RecordedTrack], physics_dt: float,
                steps: int) -> ObstacleReplay:
    """Every obstacle's recorded pose at every physics step 0 .. steps-1 (a static obstacle at
    its one pose throughout)."""
    at = np.arange(steps) * physics_dt
    n = len(obstacles)
    x, y, yaw = np.zeros((steps, n)), np.zeros((steps, n)), np.zeros((steps, n))
    present = np.zeros((steps, n), dtype=bool)
    for j, o in enumerate(obstacles):
        if o.static:
            x[:, j], y[:, j], yaw[:, j], present[:, j] = o.x[0], o.y[0], o.yaw[0], True
            continue
        x[:, j], y[:, j], yaw[:, j], present[:, j] = sample_trajectory(o.times, o.x, o.y, o.yaw, at)
    return ObstacleReplay(x, y, yaw, present)


def recorded_speeds(obstacles: Sequence[RecordedTrack], physics_dt: float,
                    steps: int) -> np.ndarray:
    """The obstacles' recorded speeds [m/s] interpolated at every physics step."""
    at = np.arange(steps) * physics_dt
    out = np.zeros((steps, len(obstacles)))
    for j, o in enumerate(obstacles):
        out[:, j] = o.speed[0] if len(o.times) == 1 else np.interp(at, o.times, o.speed)
    return out


class ReplayTraffic:
    """The recording, row for row: the ego changes nothing."""

    def __init__(self, obstacles: Sequence[RecordedTrack], physics_dt: float, steps: int):
        self._replay = replay_rows(obstacles, physics_dt, steps)
        self._speeds = recorded_speeds(obstacles, physics_dt, steps)

    def reset(self) -> ObstacleReplay:
        return self._replay  # never written: one table serves every episode

    def advance(self, step_index: int, nstep: int, ego: EgoFootprint) -> None:
        """Nothing to compute: every row is the recording's."""

    def speeds(self) -> np.ndarray:
        return self._speeds

    @property
    def rows_valid_until(self) -> int:
        return self._replay.steps - 1


def _path_arc(o: RecordedTrack) -> np.ndarray:
    """Arc length [m] of a recorded trajectory at each of its states."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(o.x), np.diff(o.y)))])


def _movable(o: RecordedTrack) -> bool:
    """A vehicle with a path to drive: dynamic, not of an open-loop kind, more than one
    state, moving somewhere."""
    return (not o.static and o.kind not in OPEN_LOOP_KINDS and len(o.times) > 1
            and _path_arc(o)[-1] > MIN_PATH_STEP)


class RecordedPaths:
    """The recorded paths of some vehicles (polylines of their recorded positions, by arc
    length), cut into pieces of PIECE segments, each with its bounding box widened by
    ON_PATH_HALF_WIDTH: a point projects only onto the pieces whose box holds it (any point
    that near a segment lies in its piece's box), all pairs at once."""

    def __init__(self, tracks: Sequence[RecordedTrack]):
        k = len(tracks)
        pieces = max((-(-(len(o.times) - 1) // PIECE) for o in tracks), default=1)
        shape = (k, pieces * PIECE)
        # Padding segments sit far away with no length: no point is ever nearest to them.
        seg_x, seg_y = np.full(shape, 1e12), np.full(shape, 1e12)
        seg_ux, seg_uy = np.ones(shape), np.zeros(shape)
        seg_length, seg_arc = np.zeros(shape), np.zeros(shape)
        lo, hi = np.full((k, pieces, 2), np.inf), np.full((k, pieces, 2), -np.inf)
        arcs, xs, ys, yaws, offsets = [], [], [], [], []
        offset = 0.0
        for j, o in enumerate(tracks):
            arc = _path_arc(o)
            keep = np.concatenate([[True], np.diff(arc) > MIN_PATH_STEP])
            arc, px, py, yaw = arc[keep], o.x[keep], o.y[keep], np.unwrap(o.yaw)[keep]
            c = len(arc) - 1
            length = np.diff(arc)
            seg_x[j, :c], seg_y[j, :c] = px[:-1], py[:-1]
            seg_ux[j, :c], seg_uy[j, :c] = np.diff(px) / length, np.diff(py) / length
            seg_length[j, :c], seg_arc[j, :c] = length, arc[:-1]
            for i, first in enumerate(range(0, c, PIECE)):
                ends = slice(first, min(first + PIECE, c) + 1)  # the piece's points
                lo[j, i] = px[ends].min(), py[ends].min()
                hi[j, i] = px[ends].max(), py[ends].max()
            arcs.append(arc + offset)
            xs.append(px)
            ys.append(py)
            yaws.append(yaw)
            offsets.append(offset)
            offset += arc[-1] + _PATH_SPACING
        self.pieces = pieces
        flat = (k * pieces, PIECE)  # one row per piece: path j's piece i is row j * pieces + i
        self.seg_x, self.seg_y = seg_x.reshape(flat), seg_y.reshape(flat)
        self.seg_ux, self.seg_uy = seg_ux.reshape(flat), seg_uy.reshape(flat)
        self.seg_length, self.seg_arc = seg_length.reshape(flat), seg_arc.reshape(flat)
        self.seg_end_arc = self.seg_arc + self.seg_length
        self.box_lo, self.box_hi = lo - ON_PATH_HALF_WIDTH, hi + ON_PATH_HALF_WIDTH
        self.path_lo, self.path_hi = self.box_lo.min(axis=1), self.box_hi.max(axis=1)
        self.piece_end_arc = self.seg_end_arc.max(axis=1).reshape(k, pieces)
        self.length = np.array([a[-1] - o for a, o in zip(arcs, offsets)])  # m, each path's
        # Every path in one strictly increasing arc-length table (path j shifted by offset[j]),
        # so one np.interp places any number of vehicles on their own paths.
        self.offset = np.array(offsets)
        self._arc = np.concatenate(arcs) if arcs else np.zeros(1)
        self._x = np.concatenate(xs) if xs else np.zeros(1)
        self._y = np.concatenate(ys) if ys else np.zeros(1)
        self._yaw = np.concatenate(yaws) if yaws else np.zeros(1)

    def pose(self, path: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, y [m] and the recorded heading [rad] at arc length ``s`` along paths ``path``."""
        at = np.clip(s, 0.0, self.length[path]) + self.offset[path]
        return (np.interp(at, self._arc, self._x), np.interp(at, self._arc, self._y),
                np.interp(at, self._arc, self._yaw))

    def near(self, paths: np.ndarray, points: np.ndarray,
             from_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The (path, piece, point) triples worth a projection: the piece of path ``paths[r]``
        (k,) reaches past ``from_s[r]`` and its box holds the point (of ``points``, m x 2).
        Returns r, the piece's row in the segment tables, and the point's index."""
        # The whole path's box first, then its pieces' boxes for the pairs that pass.
        x, y = points[:, 0], points[:, 1]
        lo, hi = self.path_lo[paths], self.path_hi[paths]  # k, 2
        r, point = np.nonzero((x > lo[:, 0:1]) & (x < hi[:, 0:1])
                              & (y > lo[:, 1:2]) & (y < hi[:, 1:2]))
        x, y = x[point, None], y[point, None]
        lo, hi = self.box_lo[paths[r]], self.box_hi[paths[r]]  # pairs, P, 2
        inside = ((x > lo[..., 0]) & (x < hi[..., 0]) & (y > lo[..., 1]) & (y < hi[..., 1])
                  & (self.piece_end_arc[paths[r]] > from_s[r, None]))
        pair, piece = np.nonzero(inside)
        r = r[pair]
        return r, paths[r] * self.pieces + piece, point[pair]

    def project(self, piece: np.ndarray, points: np.ndarray,
                from_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pairs: point ``points[i]`` (q x 2) onto the segments of piece row ``piece[i]`` that
        reach past ``from_s[i]``: arc length there, squared distance to it and the recorded
        heading there, each (q,)."""
        # By components: numpy's einsum and sum over a last axis of 2 cost more than these.
        dx = points[:, 0:1] - self.seg_x[piece]  # q, PIECE
        dy = points[:, 1:2] - self.seg_y[piece]
        ux, uy = self.seg_ux[piece], self.seg_uy[piece]
        t = np.minimum(np.maximum(dx * ux + dy * uy, 0.0), self.seg_length[piece])
        dx -= t * ux
        dy -= t * uy
        dist2 = dx * dx + dy * dy
        dist2[self.seg_end_arc[piece] <= from_s[:, None]] = np.inf  # behind
        best = dist2.argmin(axis=1)
        q = np.arange(piece.size)
        arc = self.seg_arc[piece, best] + t[q, best]
        # The recorded heading there, not the segment's: at walking pace a 0.1 s segment is
        # a few cm of jittering positions, its direction off by degrees.
        heading = np.interp(arc + self.offset[piece // self.pieces], self._arc, self._yaw)
        return arc, dist2[q, best], heading


def _on_path(arc: np.ndarray, dist2: np.ndarray, path_heading: np.ndarray,
             yaw: np.ndarray, from_s: np.ndarray) -> np.ndarray:
    """Projections (each of the same shape) that put an object heading ``yaw`` on the path
    ahead: its centre within ON_PATH_HALF_WIDTH, ahead of ``from_s``, heading within 90
    degrees of the path's."""
    return ((dist2 < ON_PATH_HALF_WIDTH ** 2) & (arc > from_s)
            & (np.cos(yaw - path_heading) > 0.0))


class ReactiveTraffic:
    """The recording, except where the ego holds a vehicle back: then that vehicle (and any
    vehicle it holds back in turn) drives its recorded path with IDM until it is back on its
    recorded schedule. Rows are written ``advance`` by ``advance``; ``reset`` restores the
    recording for a new episode (and ``idm`` for every driver; ``set_drivers`` gives each
    vehicle its own for the episode)."""

    def __init__(self, obstacles: Sequence[RecordedTrack], physics_dt: float, steps: int,
                 idm: IDMParams = IDMParams()):
        self.idm = idm
        self._drivers: IDMDrivers | None = None  # the episode's, where drawn (set_drivers)
        self._dt = physics_dt
        self._steps = steps
        self._base = replay_rows(obstacles, physics_dt, steps)
        self._base_speeds = recorded_speeds(obstacles, physics_dt, steps)
        b = self._base
        self._rows = ObstacleReplay(b.x.copy(), b.y.copy(), b.yaw.copy(), b.present.copy())
        self._speeds = self._base_speeds.copy()
        n = len(obstacles)
        self._half_length = np.array([0.5 * o.length for o in obstacles])
        self._half_width = np.array([0.5 * o.width for o in obstacles])
        mov = [j for j, o in enumerate(obstacles) if _movable(o)]
        self._mov = np.array(mov, dtype=int)  # obstacle index of each path
        self._paths = RecordedPaths([obstacles[j] for j in mov])
        at = np.arange(steps) * physics_dt
        # The recorded schedule: arc length [m] along its path at every step, and the rate
        # [m/s] at which the recording covers it, the desired speed of IDM (the file's speeds
        # differ from the positions' rate, by up to 1.2 m/s on USA_US101-4_1; IDM drives the
        # positions). After the recording's end the rate stays its last one: a vehicle still
        # behind its schedule then drives on to its path's end as the recording left.
        self._s_rec = np.zeros((steps, len(mov)))
        self._v_rec = np.zeros((steps, len(mov)))
        for c, j in enumerate(mov):
            o = obstacles[j]
            self._s_rec[:, c] = np.interp(at, o.times, _path_arc(o))
            rate = np.diff(self._s_rec[:, c]) / physics_dt
            last = int(np.searchsorted(at, o.times[-1], side="right")) - 1  # its last row
            if last >= 1:
                rate[last:] = rate[last - 1]
            self._v_rec[:-1, c] = rate
            self._v_rec[-1, c] = rate[-1] if rate.size else 0.0
        # State of the vehicles off their recording (held): arc length [m] and speed [m/s].
        self._held = np.zeros(len(mov), dtype=bool)
        self._s = np.zeros(len(mov))
        self._v = np.zeros(len(mov))
        self._valid = 0
        # Every object a vehicle may follow, the obstacles and then the ego (the last entry,
        # written per call): half extents [m] and whether it is out of the recording.
        self._object_half_length = np.append(self._half_length, 0.0)
        self._object_half_width = np.append(self._half_width, 0.0)
        self._object_unrecorded = np.zeros(n + 1, dtype=bool)
        self._object_unrecorded[n] = True

    # --- the interface ----------------------------------------------------------------------
    def reset(self) -> ObstacleReplay:
        """The recording again in every row an episode wrote (row 0 is never written)."""
        if self._valid > 0:
            rows = slice(1, self._valid + 1)
            w, b = self._rows, self._base
            for name in ("x", "y", "yaw", "present", "pos", "quat"):
                getattr(w, name)[rows] = getattr(b, name)[rows]
            self._speeds[rows] = self._base_speeds[rows]
        self._held[:] = False
        self._object_unrecorded[:-1] = False
        self._valid = 0
        self._drivers = None
        return self._rows

    @property
    def path_count(self) -> int:
        """The vehicles that may leave their recording (each with a path to drive)."""
        return len(self._mov)

    def set_drivers(self, drivers: IDMDrivers | None) -> None:
        """This episode's IDM parameters per vehicle (over ``path_count`` paths), after
        ``reset`` (which returns to ``idm`` for every vehicle); None: ``idm`` for all."""
        if drivers is not None and drivers.min_gap.shape != (self.path_count,):
            raise ValueError(f"IDM drivers for {drivers.min_gap.shape} paths; this traffic "
                             f"has {self.path_count}")
        self._drivers = drivers

    def speeds(self) -> np.ndarray:
        return self._speeds

    @property
    def rows_valid_until(self) -> int:
        return self._valid

    def advance(self, step_index: int, nstep: int, ego: EgoFootprint) -> None:
        """Rows step_index+1 .. step_index+nstep (at most the table's last) from the state at
        row ``step_index`` and the ego's there. Each vehicle's leader is found once per call
        and its IDM acceleration held over the call's steps (nuPlan likewise evaluates IDM once
        per simulation step). Past the table's last row there is nothing to write: the physics
        holds the last row."""
        last = self._steps - 1
        if self._valid == last and step_index >= last:
            return
        if step_index != self._valid:
            raise ValueError(f"advance from row {step_index}: the rows are valid up to row "
                             f"{self._valid}; advance from there (or reset)")
        k = step_index
        end = min(k + nstep, last)
        if end <= k:
            return
        if len(self._mov) == 0:
            self._valid = end
            return
        followers = self._followers(k, ego)
        if followers.size:
            self._drive(k, end, followers, ego)
        self._valid = end

    # --- the steps of advance ---------------------------------------------------------------
    def _progress_now(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Arc length [m] and speed [m/s] of every path's vehicle at row ``k``."""
        held = self._held
        return (np.where(held, self._s, self._s_rec[k]), np.where(held, self._v, self._v_rec[k]))

    def _followers(self, k: int, ego: EgoFootprint) -> np.ndarray:
        """The paths whose vehicle may leave its recording at row ``k``. With a vehicle held,
        every present one (a held vehicle may lead any of them); else those with the ego on
        their path ahead, found by projecting the ego alone. The others follow their
        recording without a look at their leader (the recording holds it)."""
        w, mov = self._rows, self._mov
        live = np.flatnonzero(w.present[k, mov])
        if self._held.any():
            return live
        point = np.array([[ego.x, ego.y]])
        s_now = self._s_rec[k]
        r, piece, _ = self._paths.near(live, point, s_now[live])
        if r.size == 0:
            return r
        path = live[r]
        arc, dist2, heading = self._paths.project(piece, point[[0] * r.size], s_now[path])
        return np.unique(path[_on_path(arc, dist2, heading, ego.yaw, s_now[path])])

    def _leaders(self, k: int, paths: np.ndarray, s_now: np.ndarray, ego: EgoFootprint
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each path, the bumper gap [m] to its nearest object ahead on it at row ``k``
        (inf for none), that object's speed along the path [m/s], and whether the object is
        out of the recording (the ego or a held vehicle)."""
        w, n = self._rows, self._half_length.size
        points = np.empty((n + 1, 2))
        points[:n, 0], points[:n, 1] = w.x[k], w.y[k]
        points[n] = (ego.x, ego.y)
        yaw = np.append(w.yaw[k], ego.yaw)
        own = self._mov[paths]
        row, piece, obj = self._paths.near(paths, points, s_now)
        keep = (obj == n) | w.present[k, np.minimum(obj, n - 1)]
        keep &= obj != own[row]  # itself
        row, piece, obj = row[keep], piece[keep], obj[keep]
        arc, dist2, heading = self._paths.project(piece, points[obj], s_now[row])
        on = _on_path(arc, dist2, heading, yaw[obj], s_now[row])
        row, obj, arc, heading = row[on], obj[on], arc[on], heading[on]
        # The nearest ahead per path: sort the pairs by path, then by arc length.
        order = np.lexsort((arc, row))
        row, obj, heading = row[order], obj[order], heading[order]
        first = np.concatenate([[True], row[1:] != row[:-1]]) if row.size else row.astype(bool)
        row, leader, heading = row[first], obj[first], heading[first]
        relative = yaw[leader] - heading
        # The gap is the distance of the centres less the half extents along the path (the
        # leader's at its heading): nuPlan measures footprints' distance, and the arc length
        # of a recorded path runs longer than the way (its positions jitter by centimetres
        # every 0.1 s: 3.1% over vehicle 427's path on USA_US101-4_1, at 1 m/s). The leader's
        # speed counts along the path (nuPlan projects it likewise).
        self._object_half_length[n] = ego.half_length
        self._object_half_width[n] = ego.half_width
        half_length = self._object_half_length[leader]
        half_width = self._object_half_width[leader]
        along = half_length * np.abs(np.cos(relative)) + half_width * np.abs(np.sin(relative))
        centres = np.hypot(points[leader, 0] - w.x[k, own[row]],
                           points[leader, 1] - w.y[k, own[row]])
        gap = np.full(paths.size, np.inf)
        gap[row] = centres - self._half_length[own[row]] - along
        speed = np.append(self._speeds[k], ego.speed)
        v_lead = np.zeros(paths.size)
        v_lead[row] = speed[leader] * np.cos(relative)
        unrecorded = np.zeros(paths.size, dtype=bool)
        unrecorded[row] = self._object_unrecorded[leader]
        return gap, v_lead, unrecorded

    def _drive(self, k: int, end: int, paths: np.ndarray, ego: EgoFootprint) -> None:
        """IDM over rows k+1 .. end for the vehicles of ``paths`` that leave, or are off,
        their recording; the others keep the recording's rows."""
        p, dt, mov = self.idm, self._dt, self._mov
        if self._drivers is not None:
            p = self._drivers.of(paths)
        s_all, v_all = self._progress_now(k)
        s, v = s_all[paths], v_all[paths]
        gap, v_lead, unrecorded = self._leaders(k, paths, s, ego)
        v0 = np.maximum(self._v_rec[k, paths], p.min_desired_speed)
        a = idm_acceleration(p, v, v0, gap, v_lead)
        # Constant acceleration over the call, exactly integrated; a braking vehicle stops.
        t = dt * np.arange(1, end - k + 1)[:, None]
        t_stop = np.divide(v, -a, out=np.full_like(a, np.inf), where=a < 0.0)
        tt = np.minimum(t, t_stop)
        s_idm = s + (v + 0.5 * a * tt) * tt  # (rows, paths)
        v_idm = np.maximum(v + a * tt, 0.0)
        s_rec = self._s_rec[k + 1:end + 1, paths]
        was_held = self._held[paths]
        # On its recording: it leaves when a leader out of the recording puts IDM behind the
        # recording's place at the call's end; its rows are the recording's wherever IDM's
        # are not behind them (so the hand-over is continuous).
        leaves = ~was_held & unrecorded & (s_idm[-1] < s_rec[-1])
        # Off its recording: it snaps back at the first row where IDM has caught up.
        caught = np.logical_or.accumulate(s_idm >= s_rec, axis=0)
        off = np.where(was_held[None, :], ~caught, leaves[None, :] & (s_idm < s_rec))
        self._held[paths] = off[-1]
        self._object_unrecorded[mov[paths]] = off[-1]
        self._s[paths], self._v[paths] = s_idm[-1], v_idm[-1]
        r, c = np.nonzero(off)
        if r.size == 0:
            return
        row, obstacle = k + 1 + r, mov[paths[c]]
        x, y, yaw = self._paths.pose(paths[c], s_idm[r, c])
        w = self._rows
        w.x[row, obstacle], w.y[row, obstacle], w.yaw[row, obstacle] = x, y, yaw
        w.present[row, obstacle] = True
        w.pos[row, obstacle, 0], w.pos[row, obstacle, 1], w.pos[row, obstacle, 2] = x, y, 0.0
        # A yaw-only quaternion: its x and y parts are 0 in every row already.
        w.quat[row, obstacle, 0], w.quat[row, obstacle, 3] = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
        self._speeds[row, obstacle] = v_idm[r, c]
