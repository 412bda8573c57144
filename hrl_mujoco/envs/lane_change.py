"""The lane-change environment (Gymnasium API).

One ``step`` is one decision of the hierarchical agent: the action type decodes it into
(option, choice), the controller turns that into a step plan and, once per control period,
into actuator commands (hrl_mujoco/envs/control.py), and the task judges what happened
(hrl_mujoco/envs/task.py). The step loop itself is small hooks in the HighwayEnv manner:
``_control_step`` advances the physics by one control period, the task reads the events,
``task.rewards`` returns the named reward terms.

The observation is the paper's 14 values (hrl_mujoco/envs/observation.py).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from hrl_mujoco.controllers.gains import ControllerGains, load_gains
from hrl_mujoco.envs import planner
from hrl_mujoco.envs.actions import FlatActions, HierarchicalActions
from hrl_mujoco.envs.config import COMMONROAD_ONLY_FIELDS, CONDITION_FIELDS, ScenarioConfig
from hrl_mujoco.envs.control import gains_file, gains_path, make_controller
from hrl_mujoco.envs.observation import OBS_SIZE, LaneChangeObservation, obs_scale
from hrl_mujoco.envs.scenarios import scenario_fields
from hrl_mujoco.envs.task import LaneChangeTask, LaneKeepingWatch, LaneWatch, StepEvents
from hrl_mujoco.sim.interface import VehiclePhysics
from hrl_mujoco.sim.physics import EgoState, ScenePhysics
from hrl_mujoco.sim.vehicle import VehicleParams

__all__ = ["OBS_SIZE", "TRACE_FIELDS", "LaneChangeEnv", "LaneChangeFlatEnv", "obs_scale"]

MAX_HEIGHT_CHANGE = 0.5  # m; the chassis leaving its ride height by more means a flip or a jump

# Per-control-period record fields (when ``record_trace`` is on): used by metrics and videos.
# cross_track [m]: the ego's signed distance from the path it tracks (left +; NaN without a
# path); lane_change: 1 while a lane change's blend is under way (before its waypoint), else 0.
TRACE_FIELDS = ("t", "x", "y", "yaw", "speed", "lateral_speed", "yaw_rate", "steer", "throttle",
                "brake", "option", "choice", "cross_track", "lane_change")


def make_physics(cfg: ScenarioConfig, vehicle: VehicleParams) -> VehiclePhysics:
    """The vehicle model the config names: MuJoCo's contact physics, or a reduced model."""
    args = (cfg.road.lane_width, cfg.road.road_length, cfg.road.road_start, cfg.vehicle.physics_dt, vehicle,
            cfg.control.control_period, cfg.traffic.target_lane_cars)
    if cfg.vehicle.dynamics == "mujoco":
        physics: VehiclePhysics = ScenePhysics(*args)
    else:
        from hrl_mujoco.sim.reduced import ReducedPhysics

        physics = ReducedPhysics(*args, dynamics=cfg.vehicle.dynamics)
    physics.set_friction_patches(cfg.road.friction_patches)
    return physics


class LaneChangeEnv(gym.Env):
    """Urban lane change around a parked car with traffic in the target lane (MultiDiscrete)."""

    # render_fps: one frame per control period (the instance's metadata has its own rate).
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array", "rgb_array_list"],
                                          "render_fps": 20}
    action_type_class: ClassVar[type] = HierarchicalActions

    def __init__(self, render_mode: str | None = None, camera: str = "chase", width: int = 640,
                 height: int = 480, scenario: str | None = None,
                 config: ScenarioConfig | None = None, **overrides: Any):
        """``render_mode``: None, 'rgb_array' (render() gives the current frame),
        'rgb_array_list' (the frames since the last render(), one per control period) or
        'human' (a MuJoCo viewer window, updated every control period); ``camera`` 'chase' or
        'top' and the frame size in pixels. The scenario: ``config`` (a ScenarioConfig built by
        the caller), else ``scenario``, a preset name (hrl_mujoco/envs/scenarios.py: paper,
        dense, urban50, wet, icy) or a .toml/.json file of fields; every other keyword is a
        scenario field (flat or section name), over those."""
        if config is not None and scenario is not None:
            raise ValueError("give the scenario as config or as scenario, not both")
        if config is None:
            fields = scenario_fields(scenario) if scenario is not None else {}
            config = ScenarioConfig.from_overrides(**fields)
        self.config = cfg = config.replace(**overrides)
        flat = cfg.to_flat()
        for name in COMMONROAD_ONLY_FIELDS:
            if flat[name] != 0.0:
                raise ValueError(f"scenario field '{name}' applies to CommonRoad scenario files "
                                 f"only (--scenario FILE.xml); leave it at 0 here")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of "
                             f"{', '.join(self.metadata['render_modes'])}")
        if camera not in ("chase", "top"):
            raise ValueError(f"camera {camera!r} is not one of chase, top")
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / cfg.control.control_period}
        self._view = (camera, int(width), int(height))
        self._frames: list[np.ndarray] = []  # rgb_array_list: since the last render()
        self._viewer = None
        self.vehicle = cfg.vehicle_params
        self.physics = make_physics(cfg, self.vehicle)
        self.physics.set_conditions(cfg.vehicle.tyre_friction, cfg.vehicle.ego_mass_scale)
        self._base_config = cfg  # the config episodes start from (set_conditions; reset options apply on top)
        self.task = LaneChangeTask(cfg, self.physics)
        self.action_type = self.action_type_class()
        self.action_space = self.action_type.space
        path = gains_path(cfg)
        self.gains_file = gains_file(cfg)  # the gains file used (gains_label), PID/MPC only
        self.controller = make_controller(cfg, None if path is None else load_gains(path))
        # Finite bounds far outside anything the scene produces (m, m/s, ratios, lane ids).
        self.observation = LaneChangeObservation(cfg, self.task)
        self.obs_size = self.observation.size
        self.observation_space = self.observation.space
        self.render_mode = render_mode
        self._renderer = None
        self._recorder = None  # gymnasium's RecordVideo around this env (rgb_array)
        self.record_trace = False  # set True to get info["trace"] (per control period)
        self.control_callback: Callable[[LaneChangeEnv], None] | None = None  # e.g. video frames
        self.decision = (0, 0)  # the (option, choice) being executed
        self.subtrajectory: planner.SubTrajectory | None = None
        self.step_events = StepEvents()
        self._done = True

    def set_gains(self, gains: ControllerGains) -> None:
        """Use these PID gains from the next step on (the config's ``gains`` file by default);
        with ``controller='mpc'``, the MPC built from the plants in their provenance."""
        self.controller = make_controller(self.config, gains)

    @property
    def gains(self) -> ControllerGains | None:
        return getattr(self.controller, "gains", None)

    def set_conditions(self, **fields: Any) -> None:
        """Change physics and sensing conditions (CONDITION_FIELDS) from the next episode on
        (``reset(options=...)`` changes them for one episode)."""
        self._base_config = self._with_conditions(self._base_config, fields)
        self._use_config(self._base_config)

    @staticmethod
    def _with_conditions(config: ScenarioConfig, fields: dict[str, Any]) -> ScenarioConfig:
        bad = [k for k in fields if k not in CONDITION_FIELDS]
        if bad:
            raise ValueError(f"'{bad[0]}' is not a condition field (known: "
                             f"{', '.join(CONDITION_FIELDS)})")
        return config.replace(**fields) if fields else config

    def _use_config(self, config: ScenarioConfig) -> None:
        self.config = config
        self.task.cfg = config
        self.controller.cfg = config
        self.observation.cfg = config
        self.physics.set_conditions(config.vehicle.tyre_friction, config.vehicle.ego_mass_scale)

    # --- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """``options``: condition fields (CONDITION_FIELDS) for this episode only."""
        super().reset(seed=seed)
        if options or self.config is not self._base_config:
            self._use_config(self._with_conditions(self._base_config, dict(options or {})))
        cfg = self.config
        self.task.initialize_episode(self.np_random)
        self._ride_height = self.physics.ego_height()
        self.controller.reset(cfg.vehicle.ego_start_speed)
        # Direct control is judged for lane invasion over the whole episode (task.py).
        self._lane_keeping = (LaneKeepingWatch(self.task) if cfg.control.mode == "direct"
                              else None)
        self.decision = (0, 0)
        self.subtrajectory = None
        self.step_events = StepEvents()
        self._done = False
        self._delayed = deque([(0.0, 0.0, 1.0)] * cfg.delay_periods)  # braked until it arrives
        self.observation.reset()
        ego = self.physics.ego()
        obs = self.observation(ego, self.np_random)
        if self.render_mode in ("rgb_array_list", "human"):
            self._frames = []
            self._render_period()
        elif self.render_mode == "rgb_array" and self._recorder is None:
            from hrl_mujoco.envs.wrappers import calling_recorder

            self._recorder = calling_recorder(self)
        return obs, self._info(ego, None, {}, {}, None)

    def set_record_video_wrapper(self, wrapper: Any) -> None:
        """The gymnasium RecordVideo to hand a frame of every control period (found at reset()
        when it wraps this env; highway-env's name for the same call)."""
        self._recorder = wrapper

    def step(self, action):
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        option, choice = self.decision = self.action_type.decode(action)
        cfg, task = self.config, self.task
        ego = self.physics.ego()
        context = task.decision_context(ego)
        events = self.step_events = StepEvents()  # readable by control_callback (videos)
        plan = self.controller.begin(option, choice, ego, task.lane_of(ego.y))
        self.subtrajectory = plan.subtrajectory
        watch = self._lane_keeping or LaneWatch(task, ego, plan.follow_lane, plan.follow_from_x)
        t0 = self.physics.time
        while True:
            ego = self._control_step(ego, self.controller(ego), events)
            watch.update(ego, events)
            if task.ends_episode(ego, events):
                break
            now = self.physics.time
            if (ego.x >= plan.end_x or now - t0 >= plan.time_bound - 1e-9
                    or now >= cfg.task.time_limit - 1e-9):
                break
            if self._recorder is not None:  # a period between steps: the wrapper sees the last
                from hrl_mujoco.envs.wrappers import hand_frame

                hand_frame(self._recorder)
        if self.physics.diverged():
            events.physics_fault = True
        events.duration = self.physics.time - t0
        success, termination, terminated, truncated = task.outcome(ego, events)
        self._done = terminated or truncated
        option_terms, planner_terms = task.rewards(option, choice, ego, context, events, success)
        reward = sum(option_terms.values()) + sum(planner_terms.values())
        obs = self.observation(ego, self.np_random) if not events.physics_fault else (
            self.observation.last)
        info = self._info(ego, events, option_terms, planner_terms, termination)
        info["success"] = success
        info.update(self.controller.step_info())
        return obs, float(reward), terminated, truncated, info

    def render(self):
        """As ``render_mode`` says (None: nothing, returns None)."""
        if self.render_mode == "rgb_array":
            return self._frame()
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        if self.render_mode == "human":
            self._show()
        else:
            gym.logger.warn("render() called without a render_mode: make the env with "
                            "render_mode='rgb_array', 'rgb_array_list' or 'human'")
        return None

    @property
    def model(self):
        """The drawn scene's MuJoCo model (rendering)."""
        return self.physics.model

    def frame_view(self):
        """The state a rendered frame shows (hrl_mujoco/envs/rendering.py's FrameView)."""
        from hrl_mujoco.envs.rendering import FrameView

        option, choice = self.decision
        options, choices = planner.decision_names(self.config.control.mode)
        return FrameView(data=self.physics.data, time=self.physics.time, ego=self.physics.ego(),
                         subtrajectory=self.subtrajectory,
                         predicted_path=self.controller.predicted_path,
                         stage_period=self.config.mpc.sample_period,
                         collision=self.step_events.collision,
                         lane_invasion=self.step_events.lane_invasion,
                         decision=f"{options[option]} / {choices[option][choice]}",
                         assists=self.assists_acting())

    def assists_acting(self) -> tuple[str, ...]:
        """The driver assists acting in the last control period (none on the reduced
        models)."""
        acting = getattr(self.physics, "assists_acting", None)
        return () if acting is None else tuple(k for k, on in acting().items() if on)

    def _frame(self) -> np.ndarray:
        if self._renderer is None:
            from hrl_mujoco.envs.rendering import EpisodeRenderer  # rendering loads OpenGL

            self._renderer = EpisodeRenderer(self, *self._view)
        return self._renderer.frame()

    def _show(self) -> None:
        if self._viewer is None:
            from hrl_mujoco.envs.rendering import open_viewer

            self._viewer = open_viewer(self.physics.model, self.physics.data)
        self.physics.sync_scene()  # a reduced model writes its state into the drawn scene
        self._viewer.sync()

    def _render_period(self) -> None:
        """After reset and every control period: the frame for rgb_array_list, the window."""
        if self.render_mode == "rgb_array_list":
            self._frames.append(self._frame())
        elif self.render_mode == "human":
            self._show()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # --- hooks ------------------------------------------------------------------------------
    def _control_step(self, ego: EgoState, controls: tuple[float, float, float],
                      events: StepEvents) -> EgoState:
        """Traffic commands (the task's), ego commands, ``substeps`` physics steps, then the
        events."""
        cfg, phys = self.config, self.physics
        t_before = phys.time
        self.task.before_control_period(ego)
        steer, throttle, brake = controls
        if self._delayed:  # actuator delay: the command sent now arrives delay_periods later
            self._delayed.append(controls)
            phys.set_ego_controls(*self._delayed.popleft())
        else:
            phys.set_ego_controls(steer, throttle, brake)
        phys.step(cfg.substeps)
        # MuJoCo resets the state (time back to 0) when it meets NaN or huge values; the cheap
        # checks here catch that and a flip, the full warning check runs once per env step.
        ego = phys.ego()
        if (phys.time < t_before or not math.isfinite(ego.x + ego.y + ego.speed + ego.yaw_rate)
                or abs(phys.ego_height() - self._ride_height) > MAX_HEIGHT_CHANGE):
            events.physics_fault = True
            return ego
        self.task.control_period_events(ego, events)
        if self.record_trace:
            events.trace.append((phys.time, ego.x, ego.y, ego.yaw, ego.speed, ego.lateral_speed,
                                 ego.yaw_rate, steer, throttle, brake, *self.decision,
                                 *self._tracking(ego)))
            events.predicted_paths.append(self.controller.predicted_path)
        if self.render_mode in ("rgb_array_list", "human"):
            self._render_period()
        if self.control_callback is not None:
            self.control_callback(self)
        return ego

    # --- helpers ----------------------------------------------------------------------------
    def _tracking(self, ego: EgoState) -> tuple[float, float]:
        """(cross_track, lane_change) of TRACE_FIELDS."""
        sub = self.subtrajectory
        if sub is None:
            return math.nan, 0.0
        changing = sub.option == planner.LANE_CHANGE and ego.x < sub.path.x_end
        return sub.path.project(ego.x, ego.y)[1], float(changing)

    def _info(self, ego: EgoState, events: StepEvents | None, option_terms: dict[str, float],
              planner_terms: dict[str, float], termination: str | None) -> dict[str, Any]:
        info: dict[str, Any] = {
            "reward_option": float(sum(option_terms.values())),
            "reward_planner": float(sum(planner_terms.values())),
            "reward_terms_option": option_terms,
            "reward_terms_planner": planner_terms,
            "collision": bool(events.collision) if events else False,
            "lane_invasion": bool(events.lane_invasion) if events else False,
            "success": False,
            "termination": termination,
            "option": self.decision[0],
            "choice": self.decision[1],
            "sim_time": self.physics.time,
            "step_duration": events.duration if events else 0.0,
            "min_gap": events.min_gap if events else math.inf,
            "ego_x": ego.x,
            "ego_y": ego.y,
            "ego_speed": ego.speed,
        }
        if self.config.task.loss_of_control_sideslip > 0.0:
            info["max_sideslip"] = events.max_sideslip if events else 0.0
        if self.record_trace and events is not None:
            info["trace"] = events.trace
            info["predicted_paths"] = events.predicted_paths  # per trace row; None: no plan
        return info


class LaneChangeFlatEnv(LaneChangeEnv):
    """The same task with Discrete(6) actions: action = option * 3 + choice."""

    action_type_class = FlatActions
