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

Observation (OBS_SIZE = 41 float32), documented in docs/commonroad.md:

    0 speed [m/s], 1 longitudinal acceleration over the last step [m/s^2], 2 yaw rate [rad/s],
    3 offset from the lane centre [m, left +], 4 heading error to the lane [rad],
    5-7 lane curvature 10, 25 and 50 m ahead [1/m],
    8 distance to the left road edge [m], 9 to the right road edge [m],
    10 goal distance [m], 11 goal direction relative to the heading [rad] (both 0 without a
    goal position), 12 1 if the goal has a position,
    13 1 if a lane exists to the left, 14 to the right,
    15-38: for lanes (left, own, right) x (ahead, behind): gap along the lane [m, bumper to
    bumper, 100 when none], lateral offset from that lane's centre [m], relative speed
    [m/s, theirs - ours], 1 if present (4 values each),
    39, 40 time to the start and to the end of the goal's time window [s] (observation.py).

Episode end: ``goal`` (CommonRoad's goal region: position, orientation, velocity and time
intervals, ``GoalRegion.is_reached`` at the file's time steps; a goal with only a time interval
is reached at the first time step inside it), ``collision`` (a MuJoCo contact with an obstacle after any physics step),
``off_road`` (a footprint corner outside the drivable area: the lanelets' union closed by
reader.ROAD_CLOSING), ``loss_of_control`` (the config's sideslip bound, when set, on a car
moving faster than SIDESLIP_MIN_SPEED), ``physics`` (a MuJoCo fault), or ``timeout`` at the
episode's horizon (reader.horizon: the goal's last time step, else the file's).

The env's concerns lie in their own modules, joined here: planning.py (a decision's
waypoints, the ego's lanelet), neighbours.py (the recorded vehicles around the ego, criticality),
observation.py, endings.py (the events and the goal), records.py and replay.py.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import shapely

from hrl_mujoco.controllers.curved_path import FrenetPath
from hrl_mujoco.controllers.gains import load_gains
from hrl_mujoco.controllers.mpc import MPCTracker
from hrl_mujoco.controllers.tracking import SideslipEstimate, WaypointTracker
from hrl_mujoco.envs.commonroad.endings import EpisodeEndings
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.neighbours import Neighbours
from hrl_mujoco.envs.commonroad.observation import OBS_SIZE, Observation
from hrl_mujoco.envs.commonroad.planning import LanePlanning, PlannedStep, smooth_heading
from hrl_mujoco.envs.commonroad.reader import (
    CommonRoadScenario,
    ScenarioFileError,
    heading_error,
    read_scenario,
    scenario_files,
)
from hrl_mujoco.envs.commonroad.records import DrivenState, EpisodeRecord, TrackingFigures
from hrl_mujoco.envs.commonroad.replay import ReplayTraffic, make_traffic, traffic_ego
from hrl_mujoco.envs.commonroad.start import place_ego
from hrl_mujoco.envs.commonroad.traffic import LaneTraffic
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.control import MPCControl, gains_file, gains_path
from hrl_mujoco.envs.scenarios import scenario_fields
from hrl_mujoco.eval.planner_score import CollisionGeometry
from hrl_mujoco.sim.network_reduced import NetworkReducedPhysics, network_physics
from hrl_mujoco.sim.physics import EgoState
from hrl_mujoco.sim.road_network import NetworkPhysics, NetworkSceneSpec, ObstacleReplay

__all__ = ["OBS_SIZE", "CommonRoadEnv", "DrivenState", "smooth_heading"]

# The MPC's steering bias estimate (CommonRoadEnv._estimate_steer_bias).
STEER_BIAS_TIME, STEER_BIAS_SPEED, STEER_BIAS_MAX = 0.5, 2.0, 0.1  # s, m/s, rad
# The MPC's steering band about the path's own steering (FrenetPath.lateral_accel_max):
# measured on DEU_A9-3_1 (27-28 m/s, results/mpc/curved): 2 and 4 m/s^2 reach the goal, 6 and
# no band leave the road.
MPC_LATERAL_ACCEL = 4.0  # m/s^2



class CommonRoadEnv(EpisodeEndings, EpisodeRecord, LanePlanning, Neighbours, Observation,
                    gym.Env):
    """A CommonRoad scenario (or one drawn per episode from several) on MuJoCo physics."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "rgb_array_list"],
                                          "render_fps": 20}

    def __init__(self, scenario: str | Path | list | None = None,
                 config: ScenarioConfig | None = None, preset: str | None = None,
                 render_mode: str | None = None, camera: str = "chase", width: int = 640,
                 height: int = 480, strict: bool = False, **overrides: Any):
        """``scenario``: a CommonRoad .xml file, a folder of them or a list; each episode
        draws one with the env's seeded generator. ``config`` / ``preset`` and the keywords:
        the testbed's scenario fields (vehicle, tyre friction, control period, gains ...).
        ``render_mode`` 'rgb_array' (render() gives the current frame) or 'rgb_array_list'
        (the frames since the last render(), one per control period), with ``camera`` 'chase'
        (behind the ego, turning with it) or 'top' and the frame size in pixels. A file of a
        folder or list that cannot be used (read, or its scene built) is skipped with a warning
        naming it and its reason, and kept in ``skipped`` as (path, reason); ``strict`` raises
        ScenarioFileError at the first such file instead, as does a single file."""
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
        self.vehicle = cfg.vehicle_params
        self._physics: dict[int, NetworkPhysics | NetworkReducedPhysics] = {}
        self.files, self.scenarios, self.skipped = self._usable(scenario_files(scenario), strict)
        for sc in self.scenarios:
            if sc.ignored:
                warnings.warn(f"scenario file {sc.path}: not modelled, ignored: "
                              f"{'; '.join(sc.ignored)}", stacklevel=2)
        self.gains_file = gains_file(cfg)
        self.gains = load_gains(gains_path(cfg))
        # The MPC (built once: its terminal costs take a moment), or None for the PID pair.
        self._mpc = (MPCControl(cfg, self.gains).tracker if cfg.control.controller == "mpc"
                     else None)
        self._traffics: dict[int, Any] = {}  # per file: ReplayTraffic or another (replay.py)
        self._lane_traffics: dict[int, LaneTraffic] = {}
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
    def _usable(self, files: list[Path], strict: bool
                ) -> tuple[list[Path], list[CommonRoadScenario], list[tuple[Path, str]]]:
        """The files that can be read and whose scene builds, their scenarios, and the others
        with their reasons (ScenarioFileError at the first with ``strict`` or a single file,
        or where none is left). The first usable file's scene is kept (the env starts on it);
        the others' are built to check them and built again when an episode draws them."""
        usable, scenarios, skipped = [], [], []
        for path in files:
            try:
                sc = read_scenario(path)
                phys = self._build_physics(sc)
            except ScenarioFileError as exc:
                if strict or len(files) == 1:
                    raise
                warnings.warn(f"{exc}: skipped", stacklevel=3)
                skipped.append((path, str(exc)))
                continue
            if not scenarios:
                self._physics[0] = phys
            usable.append(path)
            scenarios.append(sc)
        if not scenarios:
            raise ScenarioFileError(f"none of the {len(files)} scenario files can be used "
                                    f"(the first: {skipped[0][1]})")
        return usable, scenarios, skipped

    def _build_physics(self, sc: CommonRoadScenario) -> NetworkPhysics | NetworkReducedPhysics:
        cfg = self.config
        spec = NetworkSceneSpec(sc.lanelets, sc.obstacle_geometry(), cfg.vehicle.physics_dt,
                                self.vehicle.car_spec())
        try:
            phys = network_physics(spec, self.vehicle, cfg.control.control_period,
                                   cfg.vehicle.dynamics)
        except ValueError as exc:  # MuJoCo's compiler on a scene it refuses
            reason = " ".join(str(exc).split())
            raise ScenarioFileError(f"scenario file {sc.path}: its scene cannot be built "
                                    f"({reason})") from None
        phys.set_conditions(cfg.vehicle.tyre_friction)
        return phys

    def _physics_for(self, i: int) -> NetworkPhysics | NetworkReducedPhysics:
        if i not in self._physics:
            self._physics[i] = self._build_physics(self.scenarios[i])
        return self._physics[i]

    def _traffic_for(self, i: int) -> Any:
        """File ``i``'s traffic (the scenario field ``traffic``: replay.py's make_traffic)."""
        if i not in self._traffics:
            self._traffics[i] = make_traffic(self.config.task.traffic, self.scenarios[i],
                                             self.config.vehicle.physics_dt)
        return self._traffics[i]

    def _replay_for(self, i: int) -> ObstacleReplay:
        """File ``i``'s obstacle rows for a new episode (its traffic's ``reset``)."""
        return self._traffic_for(i).reset()

    def _place_ego(self, phys: NetworkPhysics | NetworkReducedPhysics,
                   sc: CommonRoadScenario) -> float:
        """The ego at the planning problem's initial state, moved by the task's seeded start
        perturbation where it is on (start.py's place_ego, which also delays the start and
        draws the reactive drivers where the task says so). Its start speed [m/s]."""
        return place_ego(self, phys, sc).speed

    # --- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.index = int(self.np_random.integers(len(self.scenarios))) if len(self.scenarios) > 1 else 0
        sc = self.scenario = self.scenarios[self.index]
        self.physics = phys = self._physics_for(self.index)
        self.traffic = self._traffic_for(self.index)
        if not isinstance(self.traffic, ReplayTraffic):
            self._lane_traffics.pop(self.index, None)  # its rows are this episode's (neighbours.py)
        self._near_key = None
        start_speed = self._place_ego(phys, sc)
        self._ride_height = phys.ego_height()
        cfg = self.config
        self.tracker: WaypointTracker | MPCTracker = self._mpc or WaypointTracker(
            self.gains, cfg.control.control_period, cfg.control.max_accel,
            cfg.control.max_decel, cfg.control.lookahead_time, cfg.control.lookahead_min,
            cfg.control.max_jerk, cfg.control.emergency_jerk, cfg.control.heading_gain_speed,
            cfg.control.emergency_decel)
        self.tracker.reset(start_speed)
        self._sideslip = SideslipEstimate(cfg.control.control_period)
        self._tracking = TrackingFigures()
        self._step_lane: Polyline | None = None
        self._steer_bias = 0.0
        if self._mpc is not None:
            self._mpc.solve_seconds, self._mpc.solve_cpu_seconds, self._mpc.fallbacks = [], [], 0
        ego = phys.ego()
        self.start_ego = ego
        corners = self._corners(ego)
        # Whether the footprint has been on the road (endings.py: leaving the road).
        self.on_road = bool(shapely.contains_xy(sc.road, corners[:, 0], corners[:, 1]).all())
        self.lanelet = self.lanelet_at(ego.x, ego.y, ego.yaw)
        self.lane = sc.network.lane_polyline(self.lanelet)
        self.min_ttc = math.inf
        self.collision: tuple[int, CollisionGeometry] | None = None  # obstacle index, geometry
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
        self.plan: PlannedStep | None = None  # the step being driven
        self._frames = []
        if self.render_mode == "rgb_array_list":
            self._frames.append(self._frame())
        return self._observe(ego), self._info(ego)

    def step(self, action):
        if self._done:
            raise RuntimeError("step() after the episode ended: call reset()")
        option, choice = (int(a) for a in np.asarray(action).ravel()[:2])
        self.decision = (option, choice)
        return self.drive(self._plan(option, choice, self.physics.ego()))

    def drive(self, plan: PlannedStep):
        """Drive one step of ``plan`` (a decision's sub-trajectory: planning.py's PlannedStep,
        from ``step``'s action or built by a planner with ``plan_step``); gymnasium's step
        result. With the plan's ``speed_law`` the tracker's target speed is that law's value at
        every control period, else the plan's ``target_speed`` throughout."""
        if self._done:
            raise RuntimeError("drive() after the episode ended: call reset()")
        phys, cfg = self.physics, self.config
        ego = phys.ego()
        self.plan = plan
        mpc = self._mpc is not None
        self.tracker.set_target(FrenetPath(plan.path, plan.lane.s, plan.lane.kappa) if mpc
                                else plan.path, plan.target_speed)
        self.tracker.speed_ref.emergency = plan.emergency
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
            else:  # the heading whose velocity runs along the line (SideslipEstimate)
                heading = plan.lane.heading(s) - self._sideslip(ego.speed, ego.lateral_speed)
            ahead = s + 0.3 * ego.speed
            if plan.speed_law is not None:
                self.tracker.target_speed = plan.speed_law(self, ego)
            steer, throttle, brake = self.tracker(s, d, heading_error(ego.yaw, heading),
                                                  ego.speed)
            if not mpc:
                steer += self.physics.wheelbase * plan.lane.curvature(ahead)
            phys.set_ego_controls(steer, throttle, brake)
            t_before = phys.time
            self.traffic.advance(phys.step_index, substeps,
                                 traffic_ego(self.traffic, ego, phys.ego_half_extents))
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
            if (s >= plan.end_s or phys.time - t_start >= plan.time_bound
                    or phys.time >= self.scenario.time_limit - 1e-9):  # the horizon ends a step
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
        label = (self.plan.label if self.plan is not None and self.plan.label
                 else f"{names[option]} / {choices[choice]}")
        return FrameView(data=self.physics.data, time=self.physics.time, ego=self.physics.ego(),
                         subtrajectory=None, predicted_path=self._predicted_world(),
                         stage_period=self._mpc.mpc.dt if self._mpc else 0.1,
                         collision=self.termination == "collision", lane_invasion=False,
                         decision=f"{self.scenario.scenario_id}: {label}")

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

    def _info(self, ego: EgoState) -> dict[str, Any]:
        return {"scenario_id": self.scenario.scenario_id, "termination": self.termination,
                "time_step": self.time_step(), "lanelet": self.lanelet,
                "collision": self.termination == "collision",
                "success": self.termination == "goal",
                "min_ttc_s": self.min_ttc, "min_thw_s": self.min_thw}

