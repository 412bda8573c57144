"""Reading a CommonRoad scenario file (commonroad-io's XML reader) into plain geometry.

``read_scenario(path)`` gives a ``CommonRoadScenario``: the lanelets (bounds, markings, links),
the obstacles' footprints and recorded states, the planning problem's initial state and goal
region, and the list of elements the testbed does not model (``ignored``). A file that cannot
be used raises ``ScenarioFileError`` (a ValueError, one line naming the file and the problem).

commonroad-io's XML reader (``commonroad.common.reader.file_reader_xml``) is used directly: its
top-level ``CommonRoadFileReader`` also imports the protobuf reader, which needs protobuf 3.20.
"""

from __future__ import annotations

import gzip
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import shapely
from shapely.ops import unary_union

from hrl_mujoco.envs.commonroad.lanes import LaneletInfo, LaneNetwork
from hrl_mujoco.envs.commonroad.names import is_scenario_name
from hrl_mujoco.envs.commonroad.trajectories import (
    States,
    keep_first_states,
    read_trajectories,
    tree_reader,
)
from hrl_mujoco.sim.road_network import LaneletGeometry, ObstacleGeometry

# The drivable area is the union of the lanelet polygons closed morphologically (grown by
# ROAD_CLOSING, then shrunk by it): adjacent lanelets of real networks leave gaps and slivers of
# a few cm between their polygons inside junctions, which a car driving across them has not
# left the road by. A gap narrower than twice ROAD_CLOSING (1 m) is filled; the outer boundary
# and wider holes (traffic islands) stay where they are.
ROAD_CLOSING = 0.5  # m
# The episode's horizon where neither the goal's time intervals nor the obstacles' recorded
# states give one (a goal without a time interval among static obstacles only).
DEFAULT_HORIZON = 20.0  # s


class ScenarioFileError(ValueError):
    """A scenario file that cannot be used: the message names the file and the problem."""


@dataclass
class RecordedObstacle:
    """An obstacle: footprint [m] and its states at times [s from the planning start]."""

    id: int
    kind: str  # CommonRoad's obstacle type ('car', 'truck', 'parkedVehicle', ...)
    length: float
    width: float
    static: bool
    times: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray


@dataclass
class StartState:
    x: float  # m, the file's coordinates
    y: float
    yaw: float  # rad
    speed: float  # m/s
    yaw_rate: float  # rad/s (0 where the file gives none)
    time_step: int


@dataclass
class CommonRoadScenario:
    path: Path
    scenario_id: str
    dt: float  # s, the file's time step
    lanelets: tuple[LaneletGeometry, ...]
    network: LaneNetwork
    road: shapely.Geometry  # the drivable area: the union of the lanelet polygons
    obstacles: list[RecordedObstacle]
    start: StartState
    goal: object  # commonroad.planning.goal.GoalRegion (``is_reached`` is its semantics)
    goal_centre: tuple[float, float] | None  # m, the goal position's centre, if it has one
    last_time_step: int  # the episode's last: the goal's latest, else horizon() of the file
    goal_areas: list | None = None  # the goal states' position shapes (shapely), if all have one
    goal_window: tuple[int, int] | None = None  # time steps: the goal's earliest start, latest end
    ignored: list[str] = field(default_factory=list)
    planning_problem_id: int = 0  # the driven planning problem's id
    benchmark_id: object = None  # commonroad.common.common_scenario.ScenarioID of the file

    @property
    def time_limit(self) -> float:
        """Seconds from the start to the episode's last time step (``last_time_step``)."""
        return (self.last_time_step - self.start.time_step) * self.dt

    def obstacle_geometry(self) -> tuple[ObstacleGeometry, ...]:
        return tuple(ObstacleGeometry(f"obstacle_{o.id}", o.length, o.width, o.static)
                     for o in self.obstacles)


def _fail(path: Path, problem: str) -> ScenarioFileError:
    return ScenarioFileError(f"scenario file {path}: {problem}")


def _marking(value: str) -> str:
    if value in ("solid", "broad_solid"):
        return "solid"
    if value in ("dashed", "broad_dashed"):
        return "dashed"
    return "none" if value == "no_marking" else "unknown"


def _lanelet_geometry(ll) -> LaneletGeometry:
    left = np.asarray(ll.left_vertices, dtype=float)[:, :2]
    right = np.asarray(ll.right_vertices, dtype=float)[:, :2]
    lm = ll.line_marking_left_vertices.value
    rm = ll.line_marking_right_vertices.value
    left_m, right_m = _marking(lm), _marking(rm)
    # Unknown markings: dashed between two lanes of one direction, solid at the road's edge.
    if left_m == "unknown":
        left_m = "dashed" if ll.adj_left is not None and ll.adj_left_same_direction else "solid"
    if right_m == "unknown":
        right_m = ("dashed" if ll.adj_right is not None and ll.adj_right_same_direction
                   else "solid")
    if ll.adj_right is not None and ll.adj_right_same_direction:
        right_m = "none" if right_m == "dashed" else right_m  # drawn once, as the right's left
    return LaneletGeometry(left, right, left_m, right_m)


def _scalar(value) -> float:
    """A state value as one number: an interval's middle, 0 for none."""
    if value is None:
        return 0.0
    if hasattr(value, "start") and hasattr(value, "end"):
        return 0.5 * (float(value.start) + float(value.end))
    return float(value)


def _position(value) -> np.ndarray:
    """A state's position as (x, y): a point, or the centre of a shape."""
    centre = getattr(value, "center", None)
    if centre is not None:
        value = centre
    if hasattr(value, "x") and hasattr(value, "y"):  # a shapely point
        return np.array([float(value.x), float(value.y)])
    return np.asarray(value, dtype=float)[:2]


def _obstacle(o, t0: int, dt: float, static: bool,
              recorded: States | None = None) -> RecordedObstacle:
    """``recorded``: the trajectory's states read from the XML (trajectories.py), in place of
    commonroad-io's."""
    length, width, offset = _footprint(o.obstacle_shape)
    states = [o.initial_state]
    if not static and recorded is None:
        traj = getattr(o.prediction, "trajectory", None)
        if traj is not None:
            states += list(traj.state_list)
    rows = [(int(s.time_step), *_position(s.position).tolist(),
             _scalar(getattr(s, "orientation", None)), _scalar(getattr(s, "velocity", None)))
            for s in states]
    if not static and recorded is not None:
        rows += recorded
    if offset is not None:
        rows = [_shifted(r, offset) for r in rows]
    steps = np.array([r[0] for r in rows])
    order = np.argsort(steps, kind="stable")
    rows = [rows[i] for i in order]
    pos = np.array([(r[1], r[2]) for r in rows])
    yaw = np.array([r[3] for r in rows])
    speed = np.array([r[4] for r in rows])
    times = (np.array([r[0] for r in rows]) - t0) * dt
    return RecordedObstacle(int(o.obstacle_id), o.obstacle_type.value, length, width, static,
                            times, pos[:, 0], pos[:, 1], yaw, speed)


def _footprint(shape) -> tuple[float, float, tuple[float, float, float] | None]:
    """An obstacle shape's box: length and width [m], and for a shape without them (a polygon
    or a shape group, in the obstacle's frame) the pose (dx, dy, dyaw) of its smallest enclosing
    rectangle in that frame (None for a rectangle or circle, centred on the state)."""
    length = float(getattr(shape, "length", 0.0) or 2.0 * getattr(shape, "radius", 0.0) or 0.0)
    width = float(getattr(shape, "width", 0.0) or 2.0 * getattr(shape, "radius", 0.0) or 0.0)
    if length > 0.0 and width > 0.0:
        return length, width, None
    geom = _shape_geometry(shape)
    if geom is None or geom.is_empty or geom.area <= 0.0:
        return length, width, None
    box = np.asarray(geom.minimum_rotated_rectangle.exterior.coords)[:4]
    sides = np.diff(np.concatenate([box, box[:1]]), axis=0)
    lengths = np.linalg.norm(sides, axis=1)
    long = int(np.argmax(lengths[:2]))
    yaw = math.atan2(sides[long, 1], sides[long, 0])
    centre = box.mean(axis=0)
    return float(lengths[long]), float(lengths[1 - long]), (float(centre[0]), float(centre[1]),
                                                            yaw)


def _shape_geometry(shape) -> shapely.Geometry | None:
    """A shape as a shapely geometry: commonroad-io's own, a polygon's vertices, or the union
    of a shape group's shapes (None for a shape of none of these forms)."""
    geom = getattr(shape, "shapely_object", None)
    if geom is not None:
        return geom
    vertices = getattr(shape, "vertices", None)
    if vertices is not None and len(vertices) >= 3:
        return shapely.Polygon(np.asarray(vertices, dtype=float)[:, :2]).buffer(0)
    parts = [_shape_geometry(s) for s in getattr(shape, "shapes", None) or ()]
    parts = [p for p in parts if p is not None]
    return unary_union(parts) if parts else None


def _shifted(row: tuple, offset: tuple[float, float, float]) -> tuple:
    """A state row (time step, x, y, yaw, speed) moved to the footprint box's centre."""
    step, x, y, yaw, speed = row
    dx, dy, dyaw = offset
    c, s = math.cos(yaw), math.sin(yaw)
    return step, x + c * dx - s * dy, y + s * dx + c * dy, yaw + dyaw, speed


# A recorded vehicle whose first state is the planning problem's initial state (same time,
# position within OWN_VEHICLE_GAP, heading within OWN_VEHICLE_HEADING) is the ego's own
# recording, which some files keep among their obstacles: replayed, it would stand inside the
# ego from the first step.
OWN_VEHICLE_GAP = 0.1  # m
OWN_VEHICLE_HEADING = 0.1  # rad


def is_the_ego(o: RecordedObstacle, start: StartState) -> bool:
    """Whether obstacle ``o`` is the planning problem's own vehicle (OWN_VEHICLE_GAP)."""
    if o.static or abs(float(o.times[0])) > 1e-9:
        return False
    turn = (float(o.yaw[0]) - start.yaw + math.pi) % (2.0 * math.pi) - math.pi
    return (math.hypot(float(o.x[0]) - start.x, float(o.y[0]) - start.y) < OWN_VEHICLE_GAP
            and abs(turn) < OWN_VEHICLE_HEADING)


def _open_tree(path: Path) -> ElementTree.ElementTree:
    """The file's XML tree; a .gz file is read through gzip."""
    if path.suffix.lower() == ".gz":
        with gzip.open(path, "rb") as f:
            return ElementTree.parse(f)
    return ElementTree.parse(path)


def horizon(goal_window: tuple[int, int] | None, obstacles: list[RecordedObstacle],
            t0: int, dt: float, goal_end: int | None = None) -> int:
    """The episode's last time step: the goal's latest time step where every goal state has a
    time interval (``goal_window``); else (a goal that may be reached at any time) the later
    of the obstacles' last recorded time step and ``goal_end`` (the latest end of the goal
    states that have a time interval); with neither after the start, DEFAULT_HORIZON s."""
    if goal_window is not None:
        return goal_window[1]
    recorded = max((t0 + round(float(o.times[-1]) / dt) for o in obstacles if not o.static),
                   default=t0)
    last = max(recorded, goal_end if goal_end is not None else t0)
    if last > t0:
        return last
    return t0 + max(1, round(DEFAULT_HORIZON / dt))


def read_scenario(path: str | Path) -> CommonRoadScenario:
    """The scenario and its first planning problem; ScenarioFileError on a file that cannot
    be used."""
    path = Path(path)
    if not path.is_file():
        raise _fail(path, "no such file")
    try:
        tree = _open_tree(path)
        root = tree.getroot()
    except ElementTree.ParseError as exc:
        raise _fail(path, f"malformed XML ({exc})") from None
    except (OSError, EOFError) as exc:  # gzip: not a gzip file, truncated
        raise _fail(path, f"cannot be read ({exc})") from None
    if root.tag != "commonRoad":
        raise _fail(path, f"not a CommonRoad file (root element <{root.tag}>)")
    from commonroad import SUPPORTED_COMMONROAD_VERSIONS

    version = root.get("commonRoadVersion")
    if version not in SUPPORTED_COMMONROAD_VERSIONS:
        raise _fail(path, f"unknown file version {version!r} (known: "
                          f"{', '.join(SUPPORTED_COMMONROAD_VERSIONS)})")
    logger = logging.getLogger("commonroad")
    level, root_level = logger.level, logging.getLogger().level
    logging.getLogger().setLevel(logging.ERROR)  # the reader logs deprecated link names
    # The recorded vehicles' states are read here; commonroad-io reads the rest of the tree.
    recorded = read_trajectories(root)
    if recorded is not None:
        keep_first_states(root)
    try:
        scenario, problems = tree_reader(path, tree).open()
    except Exception as exc:  # noqa: BLE001  (commonroad-io raises many kinds on a bad file)
        raise _fail(path, f"cannot be read ({type(exc).__name__}: {exc})") from None
    finally:
        logger.setLevel(level)
        logging.getLogger().setLevel(root_level)
    pps = list(problems.planning_problem_dict.values())
    if not pps:
        raise _fail(path, "no planning problem")
    problem = pps[0]
    ignored: list[str] = []
    if len(pps) > 1:
        ignored.append(f"{len(pps) - 1} more planning problem(s) (the first, id "
                       f"{problem.planning_problem_id}, is driven)")
    net = scenario.lanelet_network
    if not net.lanelets:
        raise _fail(path, "no lanelets")
    for name, items in (("traffic light", net.traffic_lights), ("traffic sign", net.traffic_signs),
                        ("intersection", net.intersections)):
        if items:
            ignored.append(f"{len(items)} {name}(s)")
    for name in ("environment_obstacle", "phantom_obstacle"):
        items = getattr(scenario, name, [])
        if items:
            ignored.append(f"{len(items)} {name.replace('_', ' ')}(s)")

    dt = float(scenario.dt)
    start_state = problem.initial_state
    t0 = int(start_state.time_step)
    obstacles = []
    set_based = 0
    for o in scenario.static_obstacles:
        obstacles.append(_obstacle(o, t0, dt, static=True))
    for o in obstacles:
        if not (o.length > 0.0 and o.width > 0.0):
            raise _fail(path, f"obstacle {o.id} has a shape without an area")
    people = 0
    for o in scenario.dynamic_obstacles:
        if o.prediction is not None and getattr(o.prediction, "trajectory", None) is None:
            set_based += 1
            continue
        if o.obstacle_type.value in ("pedestrian", "bicycle"):
            people += 1
        states = None
        if recorded is not None and getattr(o.prediction, "trajectory", None) is not None:
            states = recorded[int(o.obstacle_id)]
        obstacles.append(_obstacle(o, t0, dt, static=False, recorded=states))
        if not (obstacles[-1].length > 0.0 and obstacles[-1].width > 0.0):
            raise _fail(path, f"obstacle {o.obstacle_id} has a shape without an area")
    if set_based:
        ignored.append(f"{set_based} obstacle(s) with set-based predictions")
    if people:
        ignored.append(f"intentions of {people} pedestrian(s)/cyclist(s) (replayed as boxes)")

    limits = speed_limits(net)
    infos, geometry, polygons = {}, [], []
    for ll in net.lanelets:
        geometry.append(_lanelet_geometry(ll))
        polygons.append(ll.polygon.shapely_object)
        infos[ll.lanelet_id] = LaneletInfo(
            ll.lanelet_id, np.asarray(ll.center_vertices, dtype=float)[:, :2],
            np.asarray(ll.left_vertices, dtype=float)[:, :2],
            np.asarray(ll.right_vertices, dtype=float)[:, :2],
            tuple(ll.successor or ()), tuple(ll.predecessor or ()),
            ll.adj_left if ll.adj_left_same_direction else None,
            ll.adj_right if ll.adj_right_same_direction else None,
            min((limits[t] for t in ll.traffic_signs or () if t in limits), default=None))
    road = drivable_area(polygons)

    pos = _position(start_state.position)
    start = StartState(float(pos[0]), float(pos[1]),
                       _scalar(getattr(start_state, "orientation", None)),
                       _scalar(getattr(start_state, "velocity", None)),
                       _scalar(getattr(start_state, "yaw_rate", None)), t0)
    if not road.contains(shapely.Point(start.x, start.y)):
        raise _fail(path, f"the planning problem's start ({start.x:.2f}, {start.y:.2f}) is off "
                          "the road")
    own = [o for o in obstacles if is_the_ego(o, start)]
    if own:
        obstacles = [o for o in obstacles if not any(o is e for e in own)]
        ignored.append(f"obstacle(s) {', '.join(str(o.id) for o in own)}: the planning "
                       "problem's own vehicle (recorded at its start), not replayed")

    goal = problem.goal
    goal_lanelets: set[int] = set()
    centres, areas = [], []
    starts, ends = [], []
    for k, state in enumerate(goal.state_list):
        ts = getattr(state, "time_step", None)
        if ts is not None:
            starts.append(int(getattr(ts, "start", ts)))
            ends.append(int(getattr(ts, "end", ts)))
        shape = getattr(state, "position", None)
        if shape is not None:
            geom = shape.shapely_object
            shapely.prepare(geom)
            areas.append(geom)
            centres.append((geom.centroid.x, geom.centroid.y))
            for ll in net.lanelets:
                if ll.polygon.shapely_object.intersects(geom):
                    goal_lanelets.add(ll.lanelet_id)
        lanelets_of_goal = goal.lanelets_of_goal_position or {}
        goal_lanelets.update(lanelets_of_goal.get(k, []))
    # Every goal state with a time interval: the goal's window; one without (or a goal of no
    # states, which CommonRoad's GoalRegion.is_reached never finds reached): no time bound.
    window = ((min(starts), max(ends)) if ends and len(ends) == len(goal.state_list)
              else None)
    if window is not None and window[1] <= t0:
        raise _fail(path, "the goal's time interval ends before the start")
    last = horizon(window, obstacles, t0, dt, max(ends, default=None))
    centre = (float(np.mean([c[0] for c in centres])), float(np.mean([c[1] for c in centres]))) \
        if centres else None
    scenario_id = str(scenario.scenario_id)
    return CommonRoadScenario(path, scenario_id, dt, tuple(geometry),
                              LaneNetwork(infos, goal_lanelets), road, obstacles, start, goal,
                              centre, last, areas if len(areas) == len(goal.state_list) else None,
                              window, ignored, int(problem.planning_problem_id),
                              scenario.scenario_id)


def speed_limits(net) -> dict[int, float]:
    """The speed limit [m/s] of each traffic sign of a lanelet network that has one (the
    lowest of its MAX_SPEED elements, whatever the country's sign ids)."""
    out = {}
    for sign in net.traffic_signs:
        values = []
        for element in sign.traffic_sign_elements:
            if getattr(element.traffic_sign_element_id, "name", "") != "MAX_SPEED":
                continue
            try:
                values.append(float(element.additional_values[0]))
            except (IndexError, TypeError, ValueError):
                continue
        if values:
            out[sign.traffic_sign_id] = min(values)
    return out


def drivable_area(polygons: list) -> shapely.Geometry:
    """The union of the lanelet polygons (each grown by 5 cm, the tolerance of the polygons'
    shared edges) closed by ROAD_CLOSING, prepared for point queries."""
    union = unary_union([p.buffer(0.05) for p in polygons])
    road = union.buffer(ROAD_CLOSING).buffer(-ROAD_CLOSING).union(union)
    shapely.prepare(road)
    return road


def scenario_files(spec: str | Path | list) -> list[Path]:
    """The files a scenario argument names: one .xml (or .xml.gz) file, a folder's such files
    (sorted), or a list of either."""
    if isinstance(spec, (list, tuple)):
        out = []
        for s in spec:
            out += scenario_files(s)
        return out
    p = Path(spec)
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.is_file() and is_scenario_name(f.name))
        if not files:
            raise ScenarioFileError(f"scenario folder {p}: no .xml or .xml.gz files")
        return files
    if not is_scenario_name(p.name):
        raise ScenarioFileError(f"scenario {p}: not a .xml or .xml.gz file or a folder")
    return [p]


def heading_error(a: float, b: float) -> float:
    """a - b wrapped into [-pi, pi)."""
    return (a - b + math.pi) % (2.0 * math.pi) - math.pi
