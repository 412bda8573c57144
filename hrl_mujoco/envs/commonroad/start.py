"""The ego's start of a CommonRoad episode (``CommonRoadEnv._place_ego``): the planning
problem's initial state, moved by the task's seeded start perturbation where it is on, and,
under reactive traffic, the other vehicles' IDM parameters drawn for the episode.

Every perturbation is off at its default (0): the episode is then the file's, whatever the
seed. Each is drawn uniformly from the episode's seed (the env's ``np_random``):

    field                  unit   draw
    start_along_max        m      along the start heading, in +-this
    start_offset_max       m      across the start heading (left +), in +-this
    start_speed_spread     m/s    added to the start speed, in +-this (never below 0)
    start_heading_max      rad    added to the start heading, in +-this
    start_time_offset_max  steps  the ego starts k file time steps later, k in 0 .. the
                                  limit (``time_offset_limit``): the traffic is k steps on,
                                  the episode k steps shorter, the goal's window the same
    reactive_idm_spread    1      each reactive vehicle's IDM s0, T, a and b, each times its
                                  own factor in 1 +- this (traffic = 'reactive' only)

The file's tolerances: CommonRoad's initial state is exact as a rule, but a file may give an
interval for the orientation or the velocity, or a shape for the position (the reader starts at
their centres). The draws stay inside them: the heading and speed ranges are clipped to the
intervals, the along and across ranges to the shape's extent along and across the heading, and
a position outside the shape is drawn again.

A start whose footprint leaves the road, touches a vehicle or lies outside the file's position
shape is drawn again (all but the time offset), up to START_DRAWS tries; then the episode takes
the file's own start, without a time offset.

The order of the draws (one seed gives one episode): the time offset (when on and the file's
limit is above 0); then per try the across offset and the speed (both when either is on), the
along offset (when on), the heading (when on); then the drivers (when on). With only ``start_offset_max`` and
``start_speed_spread`` on, the draws are the ones those two fields always made.
"""

from __future__ import annotations

import dataclasses
import functools
import gzip
import math
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.reader import CommonRoadScenario, StartState
from hrl_mujoco.envs.commonroad.replay import make_traffic
from hrl_mujoco.sim.recorded_traffic import IDMDrivers, ReactiveTraffic

START_DRAWS = 20  # tries of a perturbed start before the file's own start is taken


@dataclasses.dataclass(frozen=True)
class StartRanges:
    """The half-widths of the start's draws (the task's fields; module docstring)."""

    along: float = 0.0  # m
    across: float = 0.0  # m
    speed: float = 0.0  # m/s
    heading: float = 0.0  # rad
    time_offset: int = 0  # file time steps (0 .. this)
    idm_spread: float = 0.0  # 1

    @classmethod
    def of_task(cls, task: Any) -> StartRanges:
        """The ranges of a config's task section (hrl_mujoco/envs/config.py TaskConfig)."""
        return cls(task.start_along_max, task.start_offset_max, task.start_speed_spread,
                   task.start_heading_max, task.start_time_offset_max, task.reactive_idm_spread)

    @property
    def moves_start(self) -> bool:
        """Whether any draw moves the ego's pose or speed."""
        return self.along > 0.0 or self.across > 0.0 or self.speed > 0.0 or self.heading > 0.0


@dataclasses.dataclass(frozen=True)
class Tolerances:
    """The tolerances a file's initial state gives (None where it is exact): the orientation
    and velocity intervals, and the position's shape (shapely, the file's coordinates)."""

    heading: tuple[float, float] | None = None  # rad
    speed: tuple[float, float] | None = None  # m/s
    position: shapely.Geometry | None = None


@dataclasses.dataclass(frozen=True)
class Start:
    """The episode's start: the ego's pose [m, rad], speed [m/s] and yaw rate [rad/s], and
    the time offset [file time steps] after the planning problem's initial time step."""

    x: float
    y: float
    yaw: float
    speed: float
    yaw_rate: float
    time_offset: int = 0


def _interval(element: ElementTree.Element | None) -> tuple[float, float] | None:
    if element is None:
        return None
    low, high = element.find("intervalStart"), element.find("intervalEnd")
    if low is None or high is None:
        return None
    return float(low.text or "nan"), float(high.text or "nan")


def _shape(element: ElementTree.Element | None) -> shapely.Geometry | None:
    """A CommonRoad position's shapes (rectangles, circles, polygons) as one geometry, None
    for a point."""
    if element is None:
        return None
    parts = []
    for rect in element.findall("rectangle"):
        length, width = float(rect.findtext("length")), float(rect.findtext("width"))
        turn = float(rect.findtext("orientation") or 0.0)
        cx, cy = float(rect.findtext("center/x")), float(rect.findtext("center/y"))
        c, s = math.cos(turn), math.sin(turn)
        corners = [(cx + c * u - s * v, cy + s * u + c * v)
                   for u, v in ((0.5 * length, 0.5 * width), (-0.5 * length, 0.5 * width),
                                (-0.5 * length, -0.5 * width), (0.5 * length, -0.5 * width))]
        parts.append(shapely.Polygon(corners))
    for circle in element.findall("circle"):
        centre = shapely.Point(float(circle.findtext("center/x")),
                               float(circle.findtext("center/y")))
        parts.append(centre.buffer(float(circle.findtext("radius"))))
    for polygon in element.findall("polygon"):
        parts.append(shapely.Polygon([(float(p.findtext("x")), float(p.findtext("y")))
                                      for p in polygon.findall("point")]))
    return shapely.union_all(parts) if parts else None


@functools.lru_cache(maxsize=512)
def file_tolerances(path: Path, planning_problem_id: int) -> Tolerances:
    """The tolerances of the initial state of planning problem ``planning_problem_id`` in the
    file at ``path`` (.xml or .xml.gz); none where the file has no such problem."""
    opener = gzip.open if path.name.lower().endswith(".gz") else open
    with opener(path, "rb") as f:
        root = ElementTree.parse(f).getroot()
    for problem in root.iter("planningProblem"):
        if problem.get("id") != str(planning_problem_id):
            continue
        state = problem.find("initialState")
        if state is None:
            break
        return Tolerances(_interval(state.find("orientation")), _interval(state.find("velocity")),
                          _shape(state.find("position")))
    return Tolerances()


def time_offset_limit(sc: CommonRoadScenario, most: int) -> int:
    """The largest time offset [file time steps] a start of ``sc`` may take, at most
    ``most``: the goal window's width (a driver who would have met the goal at the window's
    opening still meets it that much later), and short of the window's end; without a goal
    window, short of the episode's last time step."""
    t0 = sc.start.time_step
    if sc.goal_window is None:
        return max(0, min(most, sc.last_time_step - t0 - 1))
    first, last = sc.goal_window
    return max(0, min(most, last - first, last - t0 - 1))


def delayed(sc: CommonRoadScenario, steps: int) -> CommonRoadScenario:
    """``sc`` with its planning problem ``steps`` file time steps later: the start's time
    step that much on and the recorded obstacles' times (from the start) that much earlier;
    the road, the network, the goal and the episode's last time step are ``sc``'s own, and so
    are the caches the env's parts have kept on it so far (the lanes' polygons, the goal's
    stretches of lane: geometry, the same at any time)."""
    shift = steps * sc.dt
    obstacles = [o if o.static else dataclasses.replace(o, times=o.times - shift)
                 for o in sc.obstacles]
    out = dataclasses.replace(sc, start=dataclasses.replace(sc.start,
                                                            time_step=sc.start.time_step + steps),
                              obstacles=obstacles)
    fields = {f.name for f in dataclasses.fields(sc)}
    out.__dict__.update({k: v for k, v in sc.__dict__.items() if k not in fields})
    return out


def _bounds(half: float, room: tuple[float, float] | None) -> tuple[float, float]:
    """The draw's bounds about the file's value: [-half, half], inside ``room`` (the file's
    tolerance, as offsets from that value) where one is given."""
    low, high = -half, half
    if room is not None and half > 0.0:
        low, high = max(low, min(room)), min(high, max(room))
        if low > high:  # the file's value outside its own tolerance: keep the value
            low = high = 0.0
    return low, high


def _room(interval: tuple[float, float] | None, centre: float) -> tuple[float, float] | None:
    return None if interval is None else (interval[0] - centre, interval[1] - centre)


def _extent(shape: shapely.Geometry, st: StartState) -> tuple[tuple[float, float],
                                                              tuple[float, float]]:
    """The shape's extent along and across the start heading, from the start [m]."""
    ring = np.asarray(shape.convex_hull.exterior.coords) - (st.x, st.y)
    c, s = math.cos(st.yaw), math.sin(st.yaw)
    along, across = ring @ (c, s), ring @ (-s, c)
    return (float(along.min()), float(along.max())), (float(across.min()), float(across.max()))


def draw_pose(rng: np.random.Generator, st: StartState, ranges: StartRanges,
              tol: Tolerances) -> Start:
    """One perturbed start of ``st`` (the draws of one try, in the module docstring's
    order; each an offset from the file's value, so that the across and speed draws are
    the values those two fields always gave)."""
    along_room = across_room = None
    if tol.position is not None:
        along_room, across_room = _extent(tol.position, st)
    x, y, yaw, speed = st.x, st.y, st.yaw, st.speed
    if ranges.across > 0.0 or ranges.speed > 0.0:
        d = float(rng.uniform(*_bounds(ranges.across, across_room)))
        speed = max(st.speed + float(rng.uniform(*_bounds(ranges.speed,
                                                          _room(tol.speed, st.speed)))), 0.0)
        x, y = st.x + d * -math.sin(st.yaw), st.y + d * math.cos(st.yaw)
    if ranges.along > 0.0:
        v = float(rng.uniform(*_bounds(ranges.along, along_room)))
        x, y = x + v * math.cos(st.yaw), y + v * math.sin(st.yaw)
    if ranges.heading > 0.0:
        yaw = st.yaw + float(rng.uniform(*_bounds(ranges.heading, _room(tol.heading, st.yaw))))
    return Start(x, y, yaw, speed, st.yaw_rate)


def draw_drivers(rng: np.random.Generator, traffic: ReactiveTraffic,
                 spread: float) -> IDMDrivers:
    """IDM parameters for each of ``traffic``'s vehicles: its s0, T, a and b (IDMParams's)
    each times a factor drawn in 1 +- ``spread``."""
    factors = rng.uniform(1.0 - spread, 1.0 + spread, size=(traffic.path_count, 4))
    return IDMDrivers.scaled(traffic.idm, factors)


def place_ego(env: Any, phys: Any, sc: CommonRoadScenario) -> Start:
    """The episode's start on ``env`` (a CommonRoadEnv, on file ``sc`` with its physics
    ``phys`` and its traffic ``env.traffic``): the ego placed in ``phys``, and, for a start
    with a time offset, ``env.scenario`` and ``env.traffic`` those of the delayed problem
    (``delayed``); the drivers drawn where reactive traffic spreads them."""
    ranges = StartRanges.of_task(env.config.task)
    rng = env.np_random
    traffic = env.traffic
    offset = 0
    if ranges.time_offset > 0:
        limit = time_offset_limit(sc, ranges.time_offset)
        offset = int(rng.integers(0, limit + 1)) if limit > 0 else 0
    start = _fitting_start(env, phys, sc, ranges, offset)
    if start is None:  # no draw fits: the file's own start, at its own time
        st, offset = sc.start, 0
        start = Start(st.x, st.y, st.yaw, st.speed, st.yaw_rate)
        if env.traffic is not traffic:
            env.scenario, env.traffic = sc, traffic
        phys.reset(st.x, st.y, st.yaw, st.speed, st.yaw_rate, traffic.reset())
    lane_traffic = env._lane_traffics.get(env.index)
    if lane_traffic is not None and lane_traffic.replay is not phys.replay:
        del env._lane_traffics[env.index]  # kept for another (un)delayed replay
    if ranges.idm_spread > 0.0 and isinstance(env.traffic, ReactiveTraffic):
        env.traffic.set_drivers(draw_drivers(rng, env.traffic, ranges.idm_spread))
    return start


def _fitting_start(env: Any, phys: Any, sc: CommonRoadScenario, ranges: StartRanges,
                   offset: int) -> Start | None:
    """The first drawn start (at time offset ``offset``) on the road, touching no vehicle
    and inside the file's position shape, placed in ``phys``; the file's own start where
    nothing is drawn; None where no draw of START_DRAWS fits."""
    st = sc.start
    if offset > 0:
        env.scenario = sc = delayed(sc, offset)
        env.traffic = make_traffic(env.config.task.traffic, sc, env.config.vehicle.physics_dt)
    replay = env.traffic.reset()
    if not ranges.moves_start:
        start = Start(st.x, st.y, st.yaw, st.speed, st.yaw_rate, offset)
        phys.reset(st.x, st.y, st.yaw, st.speed, st.yaw_rate, replay)
        if offset == 0 or _fits(env, phys, sc, start, None):
            return start
        return None
    tol = file_tolerances(sc.path, sc.planning_problem_id)
    for _ in range(START_DRAWS):
        start = dataclasses.replace(draw_pose(env.np_random, st, ranges, tol),
                                    time_offset=offset)
        phys.reset(start.x, start.y, start.yaw, start.speed, start.yaw_rate, replay)
        if _fits(env, phys, sc, start, tol.position):
            return start
    return None


def _fits(env: Any, phys: Any, sc: CommonRoadScenario, start: Start,
          shape: shapely.Geometry | None) -> bool:
    """Whether the ego placed in ``phys`` at ``start`` stands on the road, touches no
    vehicle and lies inside the file's position shape (where one is given)."""
    if shape is not None and not shapely.covers(shape, shapely.Point(start.x, start.y)):
        return False
    corners = env._corners(phys.ego())
    return bool(shapely.contains_xy(sc.road, corners[:, 0], corners[:, 1]).all()
                and phys.ego_obstacle_contact() is None)
