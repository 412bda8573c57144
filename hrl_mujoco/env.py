"""The lane-change environment (gymnasium API).

One ``step`` is one decision of the hierarchical agent: an (option, choice) pair becomes a target
waypoint, target speed and path (hrl_mujoco/planner.py), and the PID controllers track it at the
control rate until the waypoint is reached or the step's time bound passes. The loop is written
as small hooks in the HighwayEnv manner: ``_control_step`` advances physics by one control
period, ``_events`` reads what happened, ``_rewards`` returns the named reward terms.

Observation (14 float32 values, the paper's order):
    v_e, lane_e, then for f in (obstacle, car A, car B): v_f, d_cf, d_cfr, lane_f
v in m/s; d_cf = x_f - x_e in m (positive ahead); d_cfr = d_cf / safe distance (16 m to the
stopped obstacle, 9 m to moving cars); lane ids 0 (ego lane) and 1 (target lane), from the
centre's y. With ``noise_std`` > 0 each value gets Gaussian noise of std ``noise_std`` times the
value's scale (OBS_SCALE: 5 m/s, 1 lane, the safe distance, 1 for ratios), drawn from the env's
seeded generator.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from controllers.gains import ControllerGains, load_gains
from controllers.tracking import WaypointTracker
from hrl_mujoco import planner
from hrl_mujoco.config import (CONDITION_FIELDS, OPTION_REWARD_TERMS, PLANNER_REWARD_TERMS,
                               ScenarioConfig)
from hrl_mujoco.physics import CAR_HALF_LENGTH, CAR_HALF_WIDTH, EgoState, ScenePhysics
from hrl_mujoco.traffic import SpeedProfile, traffic_commands

OBS_SIZE = 14
OBS_BOUND = 1000.0
NUM_CARS = 3  # obstacle, car A, car B
MAX_HEIGHT_CHANGE = 0.5  # m; the chassis leaving its ride height by more means a flip or a jump


def obs_scale(cfg: ScenarioConfig) -> np.ndarray:
    per_car = [(5.0, cfg.safe_distance_stopped, 1.0, 1.0)] + [
        (5.0, cfg.safe_distance_moving, 1.0, 1.0)] * 2
    return np.array([5.0, 1.0] + [v for car in per_car for v in car], dtype=np.float64)


@dataclass
class StepEvents:
    """What happened during one environment step (filled in per control period)."""

    collision: bool = False
    lane_invasion: bool = False
    off_road: bool = False
    physics_fault: bool = False
    unsafe_integral: float = 0.0  # s, integral of sum exp(-gap/scale) over the step
    min_gap: float = math.inf  # m, smallest footprint gap to any car during the step
    duration: float = 0.0  # s of simulated time
    trace: list[tuple[float, ...]] = field(default_factory=list)


# Per-control-period record fields (when ``record_trace`` is on): used by metrics and videos.
TRACE_FIELDS = ("t", "x", "y", "yaw", "speed", "lateral_speed", "yaw_rate", "steer", "throttle",
                "brake", "option", "choice")


class LaneChangeEnv(gym.Env):
    """Urban lane change around a parked car with traffic in the target lane (MultiDiscrete)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"]}

    def __init__(self, render_mode: str | None = None, **overrides: Any):
        self.config = ScenarioConfig.from_overrides(**overrides)
        cfg = self.config
        self.physics = ScenePhysics(cfg.lane_width, cfg.road_length, cfg.road_start,
                                    cfg.physics_dt)
        self.set_gains(load_gains(cfg.gains))
        self.physics.set_conditions(cfg.tyre_friction, cfg.ego_mass_scale)
        self.action_space = gym.spaces.MultiDiscrete([2, 3])
        # Finite bounds far outside anything the scene produces (m, m/s, ratios, lane ids).
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(OBS_SIZE,),
                                                dtype=np.float32)
        self.render_mode = render_mode
        self._renderer = None
        self._obs_scale = obs_scale(cfg)
        self._safe = (cfg.safe_distance_stopped, cfg.safe_distance_moving,
                      cfg.safe_distance_moving)
        self._unsafe_scale = (cfg.unsafe_scale_stopped, cfg.unsafe_scale_moving,
                              cfg.unsafe_scale_moving)
        self._lanes = [0, cfg.target_lane, cfg.target_lane]
        self._goal_x = cfg.goal_distance
        self._road_end = cfg.road_start + cfg.road_length
        self.record_trace = False  # set True to get info["trace"] (per control period)
        self.control_callback: Callable[[LaneChangeEnv], None] | None = None  # e.g. video frames
        self._profiles: list[SpeedProfile] = []
        self._current = (0, 0)
        self.subtrajectory: planner.SubTrajectory | None = None
        self.step_events = StepEvents()
        self._done = True

    def set_gains(self, gains: ControllerGains) -> None:
        """Use these PID gains from the next step on (the config's ``gains`` file by default)."""
        cfg = self.config
        self.gains = gains
        self.tracker = WaypointTracker(gains, cfg.control_period, cfg.max_accel, cfg.max_decel,
                                       cfg.lookahead_time, cfg.lookahead_min, cfg.max_jerk)

    def set_conditions(self, **fields: Any) -> None:
        """Change physics and sensing conditions (CONDITION_FIELDS) for the next episode."""
        bad = [k for k in fields if k not in CONDITION_FIELDS]
        if bad:
            raise ValueError(f"'{bad[0]}' is not a condition field (known: "
                             f"{', '.join(CONDITION_FIELDS)})")
        self.config = self.config.replace(**fields)
        self.physics.set_conditions(self.config.tyre_friction, self.config.ego_mass_scale)

    # --- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        cfg, rng = self.config, self.np_random
        obstacle_x = float(rng.uniform(cfg.obstacle_distance_min, cfg.obstacle_distance_max))
        speeds = rng.uniform(cfg.traffic_speed_min, cfg.traffic_speed_max, size=2)
        phases = rng.uniform(0.0, 2.0 * math.pi, size=2)
        self._profiles = [SpeedProfile(0.0)] + [
            SpeedProfile(float(s), cfg.traffic_speed_variation, cfg.traffic_speed_period,
                         float(p)) for s, p in zip(speeds, phases)]
        car_a_x = cfg.car_a_offset
        xs = [obstacle_x, car_a_x, car_a_x + cfg.car_b_gap]
        self.physics.reset(cfg.ego_start_speed, xs, [p(0.0) for p in self._profiles])
        self._ride_height = self.physics.ego_height()
        self.tracker.reset(cfg.ego_start_speed)
        self._current = (0, 0)
        self.subtrajectory = None
        self.step_events = StepEvents()
        self._done = False
        self._episode = {"collision": False, "lane_invasion": False}
        self._delayed = deque([(0.0, 0.0, 1.0)] * cfg.delay_periods)  # braked until it arrives
        self._last_obs = None
        ego = self.physics.ego()
        return self._observe(ego), self._info(ego, None, {}, {}, None)

    def step(self, action):
        if self._done:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        option, choice = self._decode(action)
        self._current = (option, choice)
        cfg = self.config
        ego = self.physics.ego()
        ego_lane = self._lane_of(ego.y)
        x_start = ego.x
        context = self._decision_context(ego, ego_lane)
        events = StepEvents()
        self.step_events = events  # readable by control_callback (videos mark events)
        if cfg.control == "pid":
            sub = planner.plan(option, choice, ego.x, ego.y, ego.speed, ego_lane,
                               cfg.target_lane, cfg.lane_width, cfg.max_accel, cfg.max_decel,
                               cfg.max_subtrajectory_time, cfg.wait_time)
            self.subtrajectory = sub
            self.tracker.set_target(sub.path, sub.target_speed)
            end_x = sub.end_x - cfg.waypoint_tolerance
            follow_lane, follow_from = sub.lane, sub.follow_from_x
            bound = sub.time_bound
        else:
            self.subtrajectory = None
            held = planner.DIRECT_PRIMITIVES[option][choice]
            end_x, bound = math.inf, cfg.direct_hold_time
            follow_lane, follow_from = (ego_lane, -math.inf) if option == 0 else (-1, math.inf)
        inside_lane = self._footprint_inside(ego, follow_lane)
        t0 = self.physics.time
        while True:
            if cfg.control == "pid":
                controls = self.tracker(ego.x, ego.y, ego.yaw, ego.speed)
            else:
                controls = held
            ego = self._control_step(ego, controls, events)
            if follow_lane >= 0 and ego.x >= follow_from:
                inside = self._footprint_inside(ego, follow_lane)
                if inside_lane and not inside:
                    events.lane_invasion = True
                inside_lane = inside_lane or inside
            if (events.collision or events.off_road or events.physics_fault
                    or self._success(ego, events)):
                break
            elapsed = self.physics.time - t0
            if (ego.x >= end_x or elapsed >= bound - 1e-9
                    or self.physics.time >= cfg.time_limit - 1e-9):
                break
        if self.physics.diverged():
            events.physics_fault = True
        events.duration = self.physics.time - t0
        success = self._success(ego, events)
        termination = ("physics" if events.physics_fault else "collision" if events.collision
                       else "off_road" if events.off_road else "success" if success else None)
        truncated = termination is None and self.physics.time >= cfg.time_limit - 1e-9
        if truncated:
            termination = "timeout"
        terminated = termination is not None and not truncated
        self._done = terminated or truncated
        self._episode["collision"] |= events.collision
        self._episode["lane_invasion"] |= events.lane_invasion
        option_terms, planner_terms = self._rewards(option, choice, ego, x_start, events, success,
                                                    context)
        reward = sum(option_terms.values()) + sum(planner_terms.values())
        obs = self._observe(ego) if not events.physics_fault else self._last_obs
        info = self._info(ego, events, option_terms, planner_terms, termination)
        info["success"] = success
        return obs, float(reward), terminated, truncated, info

    def render(self):
        from eval.video import render_frame  # rendering is optional and imports OpenGL

        return render_frame(self)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- hooks ------------------------------------------------------------------------------
    def _decode(self, action) -> tuple[int, int]:
        a = np.asarray(action).reshape(-1)
        if a.shape != (2,) or not self.action_space.contains(a.astype(np.int64)):
            raise ValueError(f"action must be (option in 0..1, choice in 0..2), got {action!r}")
        return int(a[0]), int(a[1])

    def _control_step(self, ego: EgoState, controls: tuple[float, float, float],
                      events: StepEvents) -> EgoState:
        """Traffic commands, ego commands, ``substeps`` physics steps, then the events."""
        cfg, phys = self.config, self.physics
        t_before = phys.time
        xs = [phys.traffic_x(i) for i in range(NUM_CARS)]
        commands = traffic_commands(t_before, xs, self._lanes, self._profiles, ego.x,
                                    self._lane_of(ego.y), ego.speed, cfg.traffic_min_gap,
                                    cfg.traffic_time_gap)
        for i, v in enumerate(commands):
            phys.set_traffic_speed(i, v)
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
        self._events(ego, events)
        if self.record_trace:
            events.trace.append((phys.time, ego.x, ego.y, ego.yaw, ego.speed, ego.lateral_speed,
                                 ego.yaw_rate, steer, throttle, brake, *self._current))
        if self.control_callback is not None:
            self.control_callback(self)
        return ego

    def _events(self, ego: EgoState, events: StepEvents) -> None:
        cfg, phys = self.config, self.physics
        ego_lane = self._lane_of(ego.y)
        c, s = abs(math.cos(ego.yaw)), abs(math.sin(ego.yaw))
        half_x = CAR_HALF_LENGTH * c + CAR_HALF_WIDTH * s  # the ego's axis-aligned half extents
        half_y = CAR_HALF_LENGTH * s + CAR_HALF_WIDTH * c
        unsafe = 0.0
        for i in range(NUM_CARS):
            dx = abs(phys.traffic_x(i) - ego.x) - half_x - CAR_HALF_LENGTH
            dy = abs(phys.traffic_lane_y[i] - ego.y) - half_y - CAR_HALF_WIDTH
            gap = math.hypot(max(dx, 0.0), max(dy, 0.0))
            events.min_gap = min(events.min_gap, gap)
            if self._lanes[i] == ego_lane:
                unsafe += math.exp(-max(dx, 0.0) / self._unsafe_scale[i])
        events.unsafe_integral += unsafe * cfg.control_period
        # Contacts are only possible where the bounding boxes touch (gap 0): skip the search else.
        if events.min_gap < cfg.collision_gap or (events.min_gap <= 0.05
                                                   and phys.ego_car_contact()):
            events.collision = True
        if ego.y - half_y < phys.spec.road_right_edge - 0.5 or (
                ego.y + half_y > phys.spec.road_left_edge + 0.5) or ego.x > self._road_end - 5.0:
            events.off_road = True

    def _rewards(self, option: int, choice: int, ego: EgoState, x_start: float,
                 events: StepEvents, success: bool, context: dict[str, Any]
                 ) -> tuple[dict[str, float], dict[str, float]]:
        """Named reward terms (weights ``reward_<term>`` in the config), option and planner."""
        cfg = self.config
        progress = min(ego.x, self._goal_x) - min(x_start, self._goal_x)
        collided = 1.0 if events.collision else 0.0
        option_terms = {
            "progress": cfg.reward_progress * progress,
            "collision": cfg.reward_collision * collided,
            "success": cfg.reward_success * (1.0 if success else 0.0),
            "option_not_required": cfg.reward_option_not_required * (
                1.0 if option == planner.LANE_CHANGE and context["in_target_lane"] else 0.0),
        }
        unsmooth = 0.0
        if option == planner.LANE_CHANGE:
            unsmooth = abs(choice - context["speed_fit_choice"])
        planner_terms = {
            "time": cfg.reward_time * events.duration,
            "collision": cfg.reward_collision * collided,
            "unsafe": cfg.reward_unsafe * events.unsafe_integral,
            "choice_not_required": cfg.reward_choice_not_required * (
                1.0 if option == planner.FOLLOW and choice == planner.WAIT
                and context["lane_ahead_clear"] else 0.0),
            "unsmoothness": cfg.reward_unsmoothness * unsmooth,
        }
        assert tuple(option_terms) == OPTION_REWARD_TERMS
        assert tuple(planner_terms) == PLANNER_REWARD_TERMS
        return option_terms, planner_terms

    # --- helpers ----------------------------------------------------------------------------
    def _decision_context(self, ego: EgoState, ego_lane: int) -> dict[str, Any]:
        """Facts at decision time that the 'not required' and smoothness terms judge against."""
        cfg, phys = self.config, self.physics
        clear = True
        horizon = cfg.safe_distance_stopped + planner.FOLLOW_CHOICES[1][0]
        for i in range(NUM_CARS):
            ahead = phys.traffic_x(i) - ego.x
            if self._lanes[i] == ego_lane and 0.0 < ahead < horizon:
                clear = False
        speeds = [v for _, v in planner.LANE_CHANGE_CHOICES]
        fit = min(range(3), key=lambda k: abs(speeds[k] - ego.speed))
        return {"in_target_lane": ego_lane == cfg.target_lane, "lane_ahead_clear": clear,
                "speed_fit_choice": fit}

    def _lane_of(self, y: float) -> int:
        lane = math.floor(y / self.config.lane_width + 0.5)
        return min(max(lane, 0), self.config.target_lane)

    def _footprint_inside(self, ego: EgoState, lane: int) -> bool:
        if lane < 0:
            return False
        half_y = CAR_HALF_LENGTH * abs(math.sin(ego.yaw)) + CAR_HALF_WIDTH * abs(math.cos(ego.yaw))
        centre = lane * self.config.lane_width
        return abs(ego.y - centre) + half_y <= 0.5 * self.config.lane_width

    def _success(self, ego: EgoState, events: StepEvents) -> bool:
        return (not events.collision and not self._episode["collision"]
                and self._lane_of(ego.y) == self.config.target_lane
                and ego.x >= self._goal_x - self.config.goal_tolerance)

    def _observe(self, ego: EgoState) -> np.ndarray:
        cfg = self.config
        if (cfg.obs_dropout > 0.0 and self._last_obs is not None
                and self.np_random.random() < cfg.obs_dropout):
            return self._last_obs  # the observation is missing: the last one is kept
        phys = self.physics
        values = [ego.speed, float(self._lane_of(ego.y))]
        for i in range(NUM_CARS):
            d = phys.traffic_x(i) - ego.x
            values += [phys.traffic_speed(i), d, d / self._safe[i], float(self._lanes[i])]
        obs = np.array(values, dtype=np.float64)
        if self.config.noise_std > 0.0:
            obs += self.np_random.normal(0.0, 1.0, OBS_SIZE) * self.config.noise_std * self._obs_scale
        self._last_obs = np.clip(obs, -OBS_BOUND, OBS_BOUND).astype(np.float32)
        return self._last_obs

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
            "option": self._current[0],
            "choice": self._current[1],
            "sim_time": self.physics.time,
            "step_duration": events.duration if events else 0.0,
            "min_gap": events.min_gap if events else math.inf,
            "ego_x": ego.x,
            "ego_y": ego.y,
            "ego_speed": ego.speed,
        }
        if self.record_trace and events is not None:
            info["trace"] = events.trace
        return info


class LaneChangeFlatEnv(LaneChangeEnv):
    """The same task with Discrete(6) actions: action = option * 3 + choice."""

    def __init__(self, render_mode: str | None = None, **overrides: Any):
        super().__init__(render_mode=render_mode, **overrides)
        self.action_space = gym.spaces.Discrete(6)

    def _decode(self, action) -> tuple[int, int]:
        a = int(np.asarray(action).reshape(()))
        if not 0 <= a < 6:
            raise ValueError(f"action must be in 0..5, got {action!r}")
        return a // 3, a % 3
