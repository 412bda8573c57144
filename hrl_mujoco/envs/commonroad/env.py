"""``hrl_mujoco/CommonRoad-v0``: a CommonRoad scenario file driven on MuJoCo's contact physics.

The scene (hrl_mujoco/sim/road_network.py) is built from the file's lanelets and obstacles
(reader.py); the recorded vehicles replay their trajectories as kinematic bodies; the ego is
the testbed's car (any vehicle preset) at the planning problem's initial state.

Action ``MultiDiscrete([3, 3])`` = (option, choice). Options: 0 follow the lane, 1 change to
the left lane, 2 change to the right lane (a change without a same-direction lane on that side
follows the lane). Choices: for lane following, the target speed ``faster`` (+2 m/s), ``keep``
or ``slower`` (-2 m/s), with the waypoint 1 s ahead at the target speed (at least 5 m); for a
lane change, ``sharp``, ``normal`` or ``wide``: the change completed 2, 2.5 or 3 s ahead at the
current speed (at least 10, 12, 14 m). Waypoints lie on the lanelet centre lines (the lane
with its route successors), and the PID pair tracks them in the lane's frame (arc length s,
offset d, heading error) with the lane's curvature as steering feedforward, or, with the
config's ``controller='mpc'``, the MPC does with the lane's curvature in its path model
(controllers/curved_path.py). A lane-following step lasts until its waypoint is passed or
1 s; a lane change until its waypoint is passed or 1 s after its planned time.

Observation (OBS_SIZE = 39 float32), documented in docs/commonroad.md:

    0 speed [m/s], 1 longitudinal acceleration over the last step [m/s^2], 2 yaw rate [rad/s],
    3 offset from the lane centre [m, left +], 4 heading error to the lane [rad],
    5-7 lane curvature 10, 25 and 50 m ahead [1/m],
    8 distance to the left road edge [m], 9 to the right road edge [m],
    10 goal distance [m], 11 goal direction relative to the heading [rad] (both 0 without a
    goal position), 12 1 if the goal has a position,
    13 1 if a lane exists to the left, 14 to the right,
    15-38: for lanes (left, own, right) x (ahead, behind): gap along the lane [m, bumper to
    bumper, 100 when none], lateral offset from that lane's centre [m], relative speed
    [m/s, theirs - ours], 1 if present (4 values each).

Episode end: ``goal`` (CommonRoad's goal region: position, orientation, velocity and time
intervals, ``GoalRegion.is_reached`` at the file's time steps; a goal with only a time interval
is reached at the first time step inside it), ``collision`` (a MuJoCo contact with an obstacle),
``off_road`` (a footprint corner outside the lanelets' union), ``loss_of_control`` (the
config's sideslip bound, when set), ``physics`` (a MuJoCo fault), or ``timeout`` at the goal's
last time step.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import shapely

from hrl_mujoco.controllers.curved_path import FrenetPath
from hrl_mujoco.controllers.gains import load_gains
from hrl_mujoco.controllers.mpc import MPCTracker
from hrl_mujoco.controllers.tracking import LanePath, WaypointTracker
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.reader import (
    CommonRoadScenario,
    heading_error,
    read_scenario,
    scenario_files,
)
from hrl_mujoco.envs.commonroad.traffic import LaneTraffic
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.control import MPCControl, gains_file, gains_path
from hrl_mujoco.envs.scenarios import scenario_fields
from hrl_mujoco.envs.task import sideslip
from hrl_mujoco.sim.network_reduced import NetworkReducedPhysics, network_physics
from hrl_mujoco.sim.physics import EgoState
from hrl_mujoco.sim.road_network import NetworkPhysics, NetworkSceneSpec, ObstacleReplay

OBS_SIZE = 39
ABSENT_GAP = 100.0  # m
SEARCH_RANGE = 100.0  # m, vehicles farther along a lane are not observed
FOLLOW_CHOICES = (2.0, 0.0, -2.0)  # m/s added to the speed: faster, keep, slower
FOLLOW_TIME, FOLLOW_MIN = 1.0, 5.0  # s, m: the follow waypoint's distance
CHANGE_CHOICES = ((2.0, 10.0), (2.5, 12.0), (3.0, 14.0))  # (s ahead, at least m): sharp..wide
STEP_SLACK = 1.0  # s past the waypoint's planned time that a step may last
MAX_SPEED = 45.0  # m/s, the highest target speed
MAX_HEIGHT_CHANGE = 0.5  # m
START_DRAWS = 20  # tries of a perturbed start before the file's own start is taken
# The MPC's steering bias estimate (CommonRoadEnv._estimate_steer_bias).
STEER_BIAS_TIME, STEER_BIAS_SPEED, STEER_BIAS_MAX = 0.5, 2.0, 0.1  # s, m/s, rad
# The MPC's steering band about the path's own steering (FrenetPath.lateral_accel_max):
# measured on DEU_A9-3_1 (27-28 m/s, results/mpc/curved): 2 and 4 m/s^2 reach the goal, 6 and
# no band leave the road.
MPC_LATERAL_ACCEL = 4.0  # m/s^2


@dataclass(frozen=True)
class DrivenState:
    """The ego at one of the file's time steps: position of the centre of gravity [m], yaw
    [rad], longitudinal and lateral speed of the centre of mass in the car frame [m/s], yaw
    rate [rad/s], the front wheels' mean steering angle [rad]."""

    time_step: int
    x: float
    y: float
    yaw: float
    speed: float
    lateral_speed: float
    yaw_rate: float
    steer: float


@dataclass
class _Step:
    """The sub-trajectory of one step, in the frame of ``lane`` (its centre-line polyline)."""

    lane: Polyline
    lanelet: int
    path: LanePath
    end_s: float
    time_bound: float
    target_speed: float


class CommonRoadEnv(gym.Env):
    """A CommonRoad scenario (or one drawn per episode from several) on MuJoCo physics."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "rgb_array_list"],
                                          "render_fps": 20}

    def __init__(self, scenario: str | Path | list | None = None,
                 config: ScenarioConfig | None = None, preset: str | None = None,
                 render_mode: str | None = None, camera: str = "chase", width: int = 640,
                 height: int = 480, **overrides: Any):
        """``scenario``: a CommonRoad .xml file, a folder of them or a list; each episode
        draws one with the env's seeded generator. ``config`` / ``preset`` and the keywords:
        the testbed's scenario fields (vehicle, tyre friction, control period, gains ...).
        ``render_mode`` 'rgb_array' (render() gives the current frame) or 'rgb_array_list'
        (the frames since the last render(), one per control period), with ``camera`` 'chase'
        (behind the ego, turning with it) or 'top' and the frame size in pixels."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of "
                             f"{', '.join(self.metadata['render_modes'])}")
        if camera not in ("chase", "top"):
            raise ValueError(f"camera {camera!r} is not one of chase, top")
        self.render_mode = render_mode
        self._view = (camera, int(width), int(height))
        self._renderers: dict[int, Any] = {}
        self._frames: list[np.ndarray] = []
        self.decision = (0, 1)
        if scenario is None:
            raise ValueError("CommonRoad-v0 needs scenario=FILE.xml, a folder or a list")
        if config is None:
            config = ScenarioConfig.from_overrides(**(scenario_fields(preset) if preset else {}))
        self.config = cfg = config.replace(**overrides)
        self.files = scenario_files(scenario)
        self.scenarios = [read_scenario(f) for f in self.files]
        for sc in self.scenarios:
            if sc.ignored:
                warnings.warn(f"scenario file {sc.path}: not modelled, ignored: "
                              f"{'; '.join(sc.ignored)}", stacklevel=2)
        self.vehicle = cfg.vehicle_params
        self.gains_file = gains_file(cfg)
        self.gains = load_gains(gains_path(cfg))
        # The MPC (built once: its terminal costs take a moment), or None for the PID pair.
        self._mpc = (MPCControl(cfg, self.gains).tracker if cfg.control.controller == "mpc"
                     else None)
        self._physics: dict[int, NetworkPhysics | NetworkReducedPhysics] = {}
        self._replays: dict[int, ObstacleReplay] = {}
        self._traffic: dict[int, LaneTraffic] = {}
        self._lines: dict[tuple[int, int, str], Polyline] = {}
        self._near_key: tuple[int, int, float, float] | None = None  # neighbours: file, row, ego
        self._near: tuple[np.ndarray, bool] = (np.zeros(0, dtype=bool), False)
        self._footprint: dict[tuple[float, float], np.ndarray] = {}  # the ego's corners, car frame
        self.action_space = gym.spaces.MultiDiscrete([3, 3])
        self.observation_space = gym.spaces.Box(-1e4, 1e4, (OBS_SIZE,), np.float32)
        self.index = 0
        self.scenario: CommonRoadScenario = self.scenarios[0]
        self.physics = self._physics_for(0)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / cfg.control.control_period}
        self.termination = None
        self._done = True

    # --- building ---------------------------------------------------------------------------
    def _physics_for(self, i: int) -> NetworkPhysics | NetworkReducedPhysics:
        if i not in self._physics:
            sc, cfg = self.scenarios[i], self.config
            spec = NetworkSceneSpec(sc.lanelets, sc.obstacle_geometry(), cfg.vehicle.physics_dt,
                                    self.vehicle.car_spec())
            phys = network_physics(spec, self.vehicle, cfg.control.control_period,
                                   cfg.vehicle.dynamics)
            phys.set_conditions(cfg.vehicle.tyre_friction)
            self._physics[i] = phys
        return self._physics[i]

    def _replay_for(self, i: int) -> ObstacleReplay:
        if i not in self._replays:
            self._replays[i] = make_replay(self.scenarios[i], self.config.vehicle.physics_dt)
        return self._replays[i]

    def _place_ego(self, phys: NetworkPhysics | NetworkReducedPhysics,
                   sc: CommonRoadScenario) -> float:
        """The ego at the planning problem's initial state, moved by the task's start
        perturbation where it is on (``start_offset_max``, ``start_speed_spread``): sideways
        across its heading and in speed by uniform draws of the episode's seed, drawn again
        (up to START_DRAWS times) while the car would stand off the road or touch a recorded
        vehicle, and the file's own start if no draw fits. Its start speed [m/s]."""
        st, task = sc.start, self.config.task
        replay = self._replay_for(self.index)
        offset_max, spread = task.start_offset_max, task.start_speed_spread
        if offset_max > 0.0 or spread > 0.0:
            nx, ny = -math.sin(st.yaw), math.cos(st.yaw)  # left of the heading
            for _ in range(START_DRAWS):
                d = float(self.np_random.uniform(-offset_max, offset_max))
                speed = max(st.speed + float(self.np_random.uniform(-spread, spread)), 0.0)
                x, y = st.x + d * nx, st.y + d * ny
                phys.reset(x, y, st.yaw, speed, st.yaw_rate, replay)
                corners = self._corners(phys.ego())
                if (shapely.contains_xy(sc.road, corners[:, 0], corners[:, 1]).all()
                        and phys.ego_obstacle_contact() is None):
                    return speed
        phys.reset(st.x, st.y, st.yaw, st.speed, st.yaw_rate, replay)
        return st.speed

    # --- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.index = int(self.np_random.integers(len(self.scenarios))) if len(self.scenarios) > 1 else 0
        sc = self.scenario = self.scenarios[self.index]
        self.physics = phys = self._physics_for(self.index)
        start_speed = self._place_ego(phys, sc)
        self._ride_height = phys.ego_height()
        cfg = self.config
        self.tracker: WaypointTracker | MPCTracker = self._mpc or WaypointTracker(
            self.gains, cfg.control.control_period, cfg.control.max_accel,
            cfg.control.max_decel, cfg.control.lookahead_time, cfg.control.lookahead_min,
            cfg.control.max_jerk)
        self.tracker.reset(start_speed)
        self._tracking = TrackingFigures()
        self._step_lane: Polyline | None = None
        self._steer_bias = 0.0
        if self._mpc is not None:
            self._mpc.solve_seconds, self._mpc.solve_cpu_seconds, self._mpc.fallbacks = [], [], 0
        ego = phys.ego()
        self.start_ego = ego
        self.lanelet = self.lanelet_at(ego.x, ego.y, ego.yaw)
        self.lane = sc.network.lane_polyline(self.lanelet)
        self.min_ttc = math.inf
        self.min_thw = math.inf
        self.jerk_sq, self.jerk_n = 0.0, 0
        self._accel_prev: float | None = None
        self._speed_prev = ego.speed
        self.trajectory: list[tuple[float, float, float, float, float]] = [
            (0.0, ego.x, ego.y, ego.yaw, ego.speed)]
        self.driven: list[DrivenState] = [self._driven_state(ego)]
        self.termination: str | None = None
        self._done = False
        self._last_accel = 0.0
        self.decision = (0, 1)
        self._frames = []
        if self.render_mode == "rgb_array_list":
            self._frames.append(self._frame())
        return self._observe(ego), self._info(ego)

    def step(self, action):
        if self._done:
            raise RuntimeError("step() after the episode ended: call reset()")
        option, choice = (int(a) for a in np.asarray(action).ravel()[:2])
        self.decision = (option, choice)
        phys, cfg = self.physics, self.config
        ego = phys.ego()
        plan = self._plan(option, choice, ego)
        mpc = self._mpc is not None
        self.tracker.set_target(FrenetPath(plan.path, plan.lane.s, plan.lane.kappa) if mpc
                                else plan.path, plan.target_speed)
        if mpc:
            self.tracker.path.steer_bias = self._steer_bias
            self.tracker.path.lateral_accel_max = MPC_LATERAL_ACCEL
        self._step_lane = plan.lane
        follow = plan.lanelet == self.lanelet
        t_start, speed_start = phys.time, ego.speed
        substeps = max(1, round(cfg.control.control_period / cfg.vehicle.physics_dt))
        termination = None
        s, d = plan.lane.project(ego.x, ego.y)
        while True:
            if mpc:
                heading = smooth_heading(plan.lane, s)
                self._estimate_steer_bias(ego)
            else:
                heading = plan.lane.heading(s)
            ahead = s + 0.3 * ego.speed
            steer, throttle, brake = self.tracker(s, d, heading_error(ego.yaw, heading),
                                                  ego.speed)
            if not mpc:
                steer += self.physics.wheelbase * plan.lane.curvature(ahead)
            phys.set_ego_controls(steer, throttle, brake)
            t_before = phys.time
            phys.step(substeps)
            ego = phys.ego()
            self._track_comfort(ego)
            self.trajectory.append((phys.time, ego.x, ego.y, ego.yaw, ego.speed))
            if self._at_file_step():
                self.driven.append(self._driven_state(ego))
            termination = self._events(ego, t_before)
            if self.render_mode == "rgb_array_list":
                self.termination = termination
                self._frames.append(self._frame())
            if termination is not None:
                break
            s, d = plan.lane.project(ego.x, ego.y)
            self._tracking.add(d, d - plan.path.y_at(s), follow)
            if s >= plan.end_s or phys.time - t_start >= plan.time_bound:
                break
        if termination is None and phys.time >= self.scenario.time_limit - 1e-9:
            termination = "timeout"
        if termination not in ("physics",):
            self.lanelet = self.lanelet_at(ego.x, ego.y, ego.yaw, prefer=plan.lanelet)
            self.lane = self.scenario.network.lane_polyline(self.lanelet)
        elapsed = max(phys.time - t_start, 1e-9)
        self._last_accel = (ego.speed - speed_start) / elapsed
        self.termination = termination
        self._done = termination is not None
        reward = 1.0 if termination == "goal" else -1.0 if termination in (
            "collision", "off_road", "loss_of_control", "physics") else 0.0
        truncated = termination == "timeout"
        terminated = termination is not None and not truncated
        return self._observe(ego), reward, terminated, truncated, self._info(ego)

    # --- rendering --------------------------------------------------------------------------
    def render(self):
        if self.render_mode == "rgb_array":
            return self._frame()
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        return None

    @property
    def model(self):
        """The drawn scene's MuJoCo model (rendering)."""
        return self.physics.model

    def frame_view(self):
        """The state a rendered frame shows (hrl_mujoco/envs/rendering.py's FrameView)."""
        from hrl_mujoco.envs.rendering import FrameView

        option, choice = self.decision
        names = ("follow", "change left", "change right")
        choices = ("faster", "keep", "slower") if option == 0 else ("sharp", "normal", "wide")
        return FrameView(data=self.physics.data, time=self.physics.time, ego=self.physics.ego(),
                         subtrajectory=None, predicted_path=self._predicted_world(),
                         stage_period=self._mpc.mpc.dt if self._mpc else 0.1,
                         collision=self.termination == "collision", lane_invasion=False,
                         decision=f"{self.scenario.scenario_id}: {names[option]} / "
                                  f"{choices[choice]}")

    def _estimate_steer_bias(self, ego: EgoState) -> None:
        """The MPC's steering bias (FrenetPath.steer_bias): the front-wheel angle (the
        tracker's estimate after the steering lag) less the kinematic bicycle's for the
        measured yaw rate, atan(L r / v), low-passed over STEER_BIAS_TIME, at speeds of at
        least STEER_BIAS_SPEED, within +-STEER_BIAS_MAX."""
        tracker = self.tracker
        assert isinstance(tracker, MPCTracker)
        if ego.speed >= STEER_BIAS_SPEED:
            kinematic = math.atan(tracker.mpc.steering.L * ego.yaw_rate / ego.speed)
            raw = tracker.steer_lag_state - kinematic
            step = 1.0 - math.exp(-self.config.control.control_period / STEER_BIAS_TIME)
            bias = self._steer_bias + (raw - self._steer_bias) * step
            self._steer_bias = min(max(bias, -STEER_BIAS_MAX), STEER_BIAS_MAX)
        tracker.path.steer_bias = self._steer_bias

    def _predicted_world(self) -> np.ndarray | None:
        """The MPC's predicted path (in the step's lane frame) in the file's x, y [m]."""
        lane = self._step_lane
        if self._mpc is None or self._mpc.predicted is None or lane is None:
            return None
        s, d = self._mpc.predicted[:, 0], self._mpc.predicted[:, 1]
        heading = lane.headings(s)
        i = np.clip(lane.s.searchsorted(s, side="right") - 1, 0, len(lane.seg_len) - 1)
        base = lane.points[i] + (s - lane.s[i])[:, None] * lane.seg_dir[i]
        return base + d[:, None] * np.stack([-np.sin(heading), np.cos(heading)], axis=1)

    def _frame(self) -> np.ndarray:
        if self.index not in self._renderers:
            from hrl_mujoco.envs.rendering import EpisodeRenderer  # rendering loads OpenGL

            self._renderers[self.index] = EpisodeRenderer(self, *self._view)
        return self._renderers[self.index].frame()

    def close(self):
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers = {}

    # --- planning ---------------------------------------------------------------------------
    def adjacent(self, side: str) -> int | None:
        """The same-direction lanelet beside the ego's on ``side`` ('left' or 'right')."""
        ll = self.scenario.network.lanelets[self.lanelet]
        return ll.left_same if side == "left" else ll.right_same

    def _plan(self, option: int, choice: int, ego: EgoState) -> _Step:
        net = self.scenario.network
        target = self.lanelet
        if option in (1, 2):
            side = self.adjacent("left" if option == 1 else "right")
            if side is not None and side in net.lanelets:
                target = side
            else:
                option = 0
        lane = self.lane if target == self.lanelet else net.lane_polyline(target)
        s, d = lane.project(ego.x, ego.y)
        if option == 0:
            speed = min(max(ego.speed + FOLLOW_CHOICES[choice], 0.0), MAX_SPEED)
            dist = max(FOLLOW_MIN, FOLLOW_TIME * speed)
            end_s = s + dist
            path = LanePath(s, d, s + min(dist, max(FOLLOW_MIN, 2.0 * ego.speed)), 0.0)
            bound = FOLLOW_TIME
        else:
            seconds, least = CHANGE_CHOICES[choice]
            speed = min(max(self.tracker.speed_ref.value, 0.0), MAX_SPEED)
            dist = max(least, seconds * max(ego.speed, 1.0))
            end_s = s + dist
            path = LanePath(s, d, end_s, 0.0)
            bound = seconds + STEP_SLACK
        return _Step(lane, target, path, end_s, bound, speed)

    def lanelet_at(self, x: float, y: float, yaw: float, prefer: int | None = None) -> int:
        """The lanelet under (x, y) whose direction is nearest ``yaw``; ``prefer`` where it is
        one of them; else the nearest centre line."""
        net = self.scenario.network
        point = shapely.Point(x, y)
        best, best_err = None, math.inf
        for k in net.lanelets:
            poly = self._polygon(k)
            if not poly.contains(point):
                continue
            line = self._line(k, "center")
            s, _ = line.project(x, y)
            err = abs(heading_error(yaw, line.heading(s)))
            if k == prefer and err < 0.8:
                return k
            if err < best_err:
                best, best_err = k, err
        if best is not None:
            return best
        return min(net.lanelets, key=lambda k: abs(self._line(k, "center").project(x, y)[1]))

    def _line(self, k: int, bound: str) -> Polyline:
        """A new Polyline of lanelet ``k``'s ``bound`` ('center', 'left' or 'right'), copied
        from one built once per scenario."""
        key = (self.index, k, bound)
        line = self._lines.get(key)
        if line is None:
            line = self._lines[key] = Polyline(getattr(self.scenario.network.lanelets[k], bound))
        return copy.copy(line)

    def _polygon(self, k: int) -> shapely.Geometry:
        cache = self.scenario.__dict__.setdefault("_polygons", {})
        if k not in cache:
            ll = self.scenario.network.lanelets[k]
            cache[k] = shapely.Polygon(np.concatenate([ll.left, ll.right[::-1]])).buffer(0.01)
            shapely.prepare(cache[k])
        return cache[k]

    # --- events and measures ----------------------------------------------------------------
    def _corners(self, ego: EgoState) -> np.ndarray:
        hx, hy = self.physics.ego_half_extents
        c, s = math.cos(ego.yaw), math.sin(ego.yaw)
        local = self._footprint.get((hx, hy))
        if local is None:
            local = self._footprint[(hx, hy)] = np.array([[hx, hy], [hx, -hy], [-hx, hy],
                                                          [-hx, -hy]])
        return np.array([ego.x, ego.y]) + local @ np.array([[c, s], [-s, c]])

    def _events(self, ego: EgoState, t_before: float) -> str | None:
        phys, cfg = self.physics, self.config
        if (phys.time < t_before or not math.isfinite(ego.x + ego.y + ego.speed)
                or abs(phys.ego_height() - self._ride_height) > MAX_HEIGHT_CHANGE
                or phys.diverged()):
            return "physics"
        if phys.ego_obstacle_contact() is not None:
            return "collision"
        corners = self._corners(ego)
        if not shapely.contains_xy(self.scenario.road, corners[:, 0], corners[:, 1]).all():
            return "off_road"
        bound = cfg.task.loss_of_control_sideslip
        if bound > 0.0 and abs(sideslip(ego, self.vehicle.b)) > bound:
            return "loss_of_control"
        if self._at_file_step():  # at the file's time steps, as commonroad-crime
            self._criticality(ego)
            if self.goal_reached(ego):
                return "goal"
        return None

    def _at_file_step(self) -> bool:
        steps = self.physics.time / self.scenario.dt
        return abs(steps - round(steps)) < 1e-6

    def _driven_state(self, ego: EgoState) -> DrivenState:
        return DrivenState(self.time_step(), ego.x, ego.y, ego.yaw, ego.speed, ego.lateral_speed,
                           ego.yaw_rate, self.physics.steer_angle())

    def time_step(self) -> int:
        """The file's time step of the current simulated time."""
        sc = self.scenario
        return sc.start.time_step + round(self.physics.time / sc.dt)

    def goal_reached(self, ego: EgoState) -> bool:
        """CommonRoad's goal semantics (GoalRegion.is_reached) on the ego's state now: some
        goal state whose every given interval (time step, position, orientation, velocity)
        holds; a goal with only a time interval is reached at the first time step inside it
        (after the start). Checked at the file's time steps, where CommonRoad's trajectories
        have their states."""
        from commonroad.scenario.state import CustomState

        areas = self.scenario.goal_areas
        step = self.time_step()
        # Cheap necessary conditions first (is_reached copies the state and the goal): some
        # goal state's time and velocity intervals and position hold.
        point = None
        for k, goal_state in enumerate(self.scenario.goal.state_list):
            ts = getattr(goal_state, "time_step", None)
            if ts is not None and not (float(getattr(ts, "start", ts)) <= step
                                       <= float(getattr(ts, "end", ts))):
                continue
            v = getattr(goal_state, "velocity", None)
            if v is not None and hasattr(v, "start") and not (
                    float(v.start) <= ego.speed <= float(v.end)):
                continue
            if areas is not None:
                point = point or shapely.Point(ego.x, ego.y)
                if not areas[k].contains(point):
                    continue
            break
        else:
            return False
        state = CustomState(position=np.array([ego.x, ego.y]), orientation=ego.yaw,
                            velocity=ego.speed, time_step=self.time_step())
        return bool(self.scenario.goal.is_reached(state))

    def _track_comfort(self, ego: EgoState) -> None:
        dt = self.config.control.control_period
        accel = (ego.speed - self._speed_prev) / dt
        if self._accel_prev is not None:
            jerk = (accel - self._accel_prev) / dt
            self.jerk_sq += jerk * jerk
            self.jerk_n += 1
        self._accel_prev, self._speed_prev = accel, ego.speed

    def _criticality(self, ego: EgoState) -> None:
        """Time headway and time to collision to the leader in the ego's lane (the nearest
        vehicle ahead within half a lane of its centre line), at the file's time steps: THW =
        gap / v_ego, TTC = gap / (v_ego - v_leader) while closing; gap bumper to bumper along
        the lane, speeds along it."""
        leader = self.neighbours(ego, self.lane)[0]
        if leader is None:
            return
        gap, _, rel_speed = leader
        if ego.speed > 0.1:
            self.min_thw = min(self.min_thw, max(gap, 0.0) / ego.speed)
        if rel_speed < -1e-6:
            self.min_ttc = min(self.min_ttc, max(gap, 0.0) / -rel_speed)

    def obstacle_states(self) -> tuple[np.ndarray, ...]:
        """x, y [m], yaw [rad] and speed [m/s] of the obstacles present now (their replay),
        and the mask of those present among all."""
        r = self.physics.replay
        k = min(self.physics.step_index, r.steps - 1)
        present = r.present[k]
        speeds = self._replay_speeds()[k]
        return r.x[k][present], r.y[k][present], r.yaw[k][present], speeds[present], present

    def _replay_speeds(self) -> np.ndarray:
        cache = self.__dict__.setdefault("_speed_tables", {})
        if self.index not in cache:
            cache[self.index] = replay_speeds(self.scenario, self.config.vehicle.physics_dt,
                                              self.physics.replay.steps)
        return cache[self.index]

    def neighbours(self, ego: EgoState, lane: Polyline | None
                   ) -> tuple[tuple[float, float, float] | None, tuple[float, float, float] | None]:
        """(ahead, behind) in ``lane``: (gap [m], offset from the lane centre [m], speed
        relative to the ego's [m/s]) of the nearest vehicle within half a lane width. A lane
        of ``LaneNetwork.lane_polyline`` takes the obstacles' projections kept per lanelet
        and replay row (``LaneTraffic``); the figures are those of ``neighbours_reference``."""
        if lane is None:
            return None, None
        if lane.lanelet is None:
            return self.neighbours_reference(ego, lane)
        r = self.physics.replay
        k = min(self.physics.step_index, r.steps - 1)
        key = (self.index, k, ego.x, ego.y)
        if self._near_key != key:
            near = r.present[k] & (np.hypot(r.x[k] - ego.x, r.y[k] - ego.y)
                                   < SEARCH_RANGE + 10.0)
            self._near_key, self._near = key, (near, bool(near.any()))
        near, any_near = self._near
        if not any_near:
            return None, None
        s_e, _ = lane.project(ego.x, ego.y)
        c = self._lane_traffic().row(lane.lanelet, k)
        if not c.count:
            return None, None
        half_e = self.physics.ego_half_extents[0]
        ahead = behind = None
        best_ahead = best_behind = math.inf
        # The obstacles' order and a strict '<' keep the first of equal distances (argmin's).
        for i, close in zip(c.positions, near[c.index].tolist()):
            if not close:
                continue
            rel = c.s[i] - s_e
            if 0.0 < rel < SEARCH_RANGE:
                if abs(rel) < best_ahead:
                    best_ahead, ahead = abs(rel), (i, rel)
            elif -SEARCH_RANGE < rel <= 0.0 and abs(rel) < best_behind:
                best_behind, behind = abs(rel), (i, rel)
        out = []
        for found in (ahead, behind):
            if found is None:
                out.append(None)
                continue
            i, rel = found
            gap = abs(rel) - half_e - 0.5 * c.length[i]
            out.append((gap, c.d[i], c.along[i] - ego.speed))
        return out[0], out[1]

    def _lane_traffic(self) -> LaneTraffic:
        if self.index not in self._traffic:
            cfg = self.config
            stride = max(1, round(cfg.control.control_period / cfg.vehicle.physics_dt))
            self._traffic[self.index] = LaneTraffic(self.scenario.network, self.physics.replay,
                                                    self._replay_speeds(), self._lengths(),
                                                    stride)
        return self._traffic[self.index]

    def neighbours_reference(self, ego: EgoState, lane: Polyline
                             ) -> tuple[tuple[float, float, float] | None,
                                        tuple[float, float, float] | None]:
        """``neighbours`` from the obstacles' states now, every obstacle projected afresh."""
        x, y, yaw, speed, present = self.obstacle_states()
        lengths = self._lengths()[present]
        near = np.hypot(x - ego.x, y - ego.y) < SEARCH_RANGE + 10.0
        x, y, yaw, speed, lengths = x[near], y[near], yaw[near], speed[near], lengths[near]
        if len(x) == 0:
            return None, None
        s_e, _ = lane.project(ego.x, ego.y)
        s, d = lane.project_many(np.stack([x, y], axis=1))
        inside = np.abs(d) < 1.75
        rel = s - s_e
        half_e = self.physics.ego_half_extents[0]
        gap = np.abs(rel) - half_e - 0.5 * lengths
        lane_heading = lane.headings(s)
        along = speed * np.cos(yaw - lane_heading)
        out = []
        for mask in (inside & (rel > 0) & (rel < SEARCH_RANGE),
                     inside & (rel <= 0) & (rel > -SEARCH_RANGE)):
            if not mask.any():
                out.append(None)
                continue
            j = np.flatnonzero(mask)[np.argmin(np.abs(rel[mask]))]
            out.append((float(gap[j]), float(d[j]), float(along[j] - ego.speed)))
        return out[0], out[1]

    def _lengths(self) -> np.ndarray:
        return np.array([o.length for o in self.scenario.obstacles])

    # --- observation and info ---------------------------------------------------------------
    def _observe(self, ego: EgoState) -> np.ndarray:
        sc, net = self.scenario, self.scenario.network
        lane = self.lane
        s, d = lane.project(ego.x, ego.y)
        obs = np.zeros(OBS_SIZE, dtype=np.float64)
        obs[0], obs[1], obs[2] = ego.speed, self._last_accel, ego.yaw_rate
        obs[3], obs[4] = d, heading_error(ego.yaw, lane.heading(s))
        obs[5:8] = [lane.curvature(s + a) for a in (10.0, 25.0, 50.0)]
        for k, side in ((8, "left"), (9, "right")):
            bound = self._line(net.outermost(self.lanelet, side), side)
            obs[k] = abs(bound.project(ego.x, ego.y)[1])
        if sc.goal_centre is not None:
            gx, gy = sc.goal_centre
            obs[10] = math.hypot(gx - ego.x, gy - ego.y)
            obs[11] = heading_error(math.atan2(gy - ego.y, gx - ego.x), ego.yaw)
            obs[12] = 1.0
        lanes = []
        for j, side in ((13, "left"), (14, "right")):
            k = self.adjacent(side)
            obs[j] = float(k is not None and k in net.lanelets)
        left, right = self.adjacent("left"), self.adjacent("right")
        for k in (left, self.lanelet, right):
            lanes.append(None if k is None or k not in net.lanelets
                         else lane if k == self.lanelet else net.lane_polyline(k))
        i = 15
        for ln in lanes:
            for car in self.neighbours(ego, ln):
                obs[i:i + 4] = (ABSENT_GAP, 0.0, 0.0, 0.0) if car is None else (*car, 1.0)
                i += 4
        return obs.astype(np.float32)

    def _info(self, ego: EgoState) -> dict[str, Any]:
        return {"scenario_id": self.scenario.scenario_id, "termination": self.termination,
                "time_step": self.time_step(), "lanelet": self.lanelet,
                "collision": self.termination == "collision",
                "success": self.termination == "goal",
                "min_ttc_s": self.min_ttc, "min_thw_s": self.min_thw}

    def episode_record(self) -> dict[str, Any]:
        """The figures of the finished (or current) episode, for evaluation."""
        st = self.start_ego
        ttc = self.min_ttc if math.isfinite(self.min_ttc) else None
        thw = self.min_thw if math.isfinite(self.min_thw) else None
        return {"scenario_id": self.scenario.scenario_id, "termination": self.termination,
                "start_x": st.x, "start_y": st.y, "start_speed": st.speed,
                "min_ttc_s": ttc, "min_thw_s": thw, "time_s": self.physics.time,
                "rms_jerk": math.sqrt(self.jerk_sq / self.jerk_n) if self.jerk_n else 0.0,
                "controller": self.config.control.controller, **self._tracking.record(),
                **self._mpc_record()}

    def _mpc_record(self) -> dict[str, Any]:
        """The MPC's solves of the episode: count, failed ones, each one's wall and CPU time
        [ms] (nothing with the PID pair)."""
        t = self._mpc
        if t is None:
            return {}
        return {"mpc_solves": len(t.solve_seconds), "mpc_fallbacks": t.fallbacks,
                "mpc_solve_ms": [1e3 * s for s in t.solve_seconds],
                "mpc_solve_cpu_ms": [1e3 * s for s in t.solve_cpu_seconds]}


def smooth_heading(lane: Polyline, s: float) -> float:
    """The centre line's heading [rad] at ``s``, linear between the segments' midpoints (so
    its rate is the vertex curvature Polyline.kappa), each segment's own beyond the first and
    last midpoints."""
    mid = lane.s[:-1] + 0.5 * lane.seg_len
    i = int(np.searchsorted(mid, s, side="right")) - 1
    if i < 0 or i >= len(mid) - 1:
        return float(lane.heading_seg[min(max(i, 0), len(mid) - 1)])
    w = (s - mid[i]) / (mid[i + 1] - mid[i])
    turn = heading_error(float(lane.heading_seg[i + 1]), float(lane.heading_seg[i]))
    return float(lane.heading_seg[i]) + w * turn


class TrackingFigures:
    """Lateral tracking over an episode's control periods: the offset from the followed
    lane's centre line in lane-following steps (peak and RMS, m), and the distance from the
    planned path (offset less the path's at the same arc length) in every step (peak, m)."""

    def __init__(self) -> None:
        self.peak_follow, self.sq_follow, self.n_follow, self.peak_path = 0.0, 0.0, 0, 0.0

    def add(self, offset: float, path_error: float, follow: bool) -> None:
        if follow:
            self.peak_follow = max(self.peak_follow, abs(offset))
            self.sq_follow += offset * offset
            self.n_follow += 1
        self.peak_path = max(self.peak_path, abs(path_error))

    def record(self) -> dict[str, float | None]:
        rms = math.sqrt(self.sq_follow / self.n_follow) if self.n_follow else None
        return {"peak_offset_follow_m": self.peak_follow if self.n_follow else None,
                "rms_offset_follow_m": rms, "peak_path_error_m": self.peak_path}


def make_replay(sc: CommonRoadScenario, physics_dt: float, margin: float = 2.0) -> ObstacleReplay:
    """Every obstacle's pose at every physics step from 0 to the time limit plus ``margin`` s."""
    steps = math.ceil((sc.time_limit + margin) / physics_dt) + 2
    at = np.arange(steps) * physics_dt
    n = len(sc.obstacles)
    x, y, yaw = np.zeros((steps, n)), np.zeros((steps, n)), np.zeros((steps, n))
    present = np.zeros((steps, n), dtype=bool)
    from hrl_mujoco.sim.road_network import sample_trajectory

    for j, o in enumerate(sc.obstacles):
        if o.static:
            x[:, j], y[:, j], yaw[:, j], present[:, j] = o.x[0], o.y[0], o.yaw[0], True
            continue
        x[:, j], y[:, j], yaw[:, j], present[:, j] = sample_trajectory(o.times, o.x, o.y, o.yaw, at)
    return ObstacleReplay(x, y, yaw, present)


def replay_speeds(sc: CommonRoadScenario, physics_dt: float, steps: int) -> np.ndarray:
    """The obstacles' recorded speeds [m/s] interpolated at every physics step."""
    at = np.arange(steps) * physics_dt
    out = np.zeros((steps, len(sc.obstacles)))
    for j, o in enumerate(sc.obstacles):
        out[:, j] = o.speed[0] if len(o.times) == 1 else np.interp(at, o.times, o.speed)
    return out
