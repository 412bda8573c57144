"""The action interface: how an (option, choice) decision becomes actuator commands.

Two parts, held by the env (HighwayEnv's action types, as small classes):

- an action type decodes the Gymnasium action into (option, choice): ``HierarchicalActions``
  for ``MultiDiscrete([2, 3])``, ``FlatActions`` for ``Discrete(6)`` (option * 3 + choice);
- a controller turns the decision into a ``StepPlan`` (when the step ends, which lane must be
  held) and then into (steer, throttle, brake) once per control period: ``WaypointControl``
  plans a sub-trajectory (hrl_mujoco/planner.py) and tracks it with the PID pair,
  ``DirectControl`` holds one of the direct-control primitives (the paper's hDDQN row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from hrl_mujoco import planner
from hrl_mujoco.config import ScenarioConfig
from hrl_mujoco.controllers.gains import ControllerGains
from hrl_mujoco.controllers.tracking import WaypointTracker
from hrl_mujoco.physics import EgoState

Controls = tuple[float, float, float]  # steer [rad], throttle [0..1], brake [0..1]


class HierarchicalActions:
    """MultiDiscrete([2, 3]): (option, choice)."""

    space = gym.spaces.MultiDiscrete([2, 3])

    def decode(self, action) -> tuple[int, int]:
        a = np.asarray(action).reshape(-1)
        if a.shape != (2,) or not self.space.contains(a.astype(np.int64)):
            raise ValueError(f"action must be (option in 0..1, choice in 0..2), got {action!r}")
        return int(a[0]), int(a[1])


class FlatActions:
    """Discrete(6): option * 3 + choice."""

    space = gym.spaces.Discrete(6)

    def decode(self, action) -> tuple[int, int]:
        a = int(np.asarray(action).reshape(()))
        if not 0 <= a < 6:
            raise ValueError(f"action must be in 0..5, got {action!r}")
        return a // 3, a % 3


@dataclass(frozen=True)
class StepPlan:
    """What one environment step is: when it ends and which lane the ego must then hold."""

    end_x: float  # m; the step ends when the ego's x passes this
    time_bound: float  # s; ... or when this much simulated time has passed
    follow_lane: int  # lane the ego follows (lane invasion is judged in it); -1: none
    follow_from_x: float  # m; lane following (and the invasion check) starts at this x
    subtrajectory: planner.SubTrajectory | None = None  # the planned path (waypoint control)


class WaypointControl:
    """Waypoints from the planner geometry, tracked by the longitudinal and lateral PIDs."""

    def __init__(self, cfg: ScenarioConfig, gains: ControllerGains):
        self.cfg = cfg
        self.gains = gains
        self.tracker = WaypointTracker(gains, cfg.control_period, cfg.max_accel, cfg.max_decel,
                                       cfg.lookahead_time, cfg.lookahead_min, cfg.max_jerk)
        self.choices = cfg.choices

    def reset(self, speed: float) -> None:
        self.tracker.reset(speed)

    def begin(self, option: int, choice: int, ego: EgoState, ego_lane: int) -> StepPlan:
        cfg = self.cfg
        sub = planner.plan(option, choice, ego.x, ego.y, ego.speed, ego_lane, cfg.target_lane,
                           cfg.lane_width, cfg.max_accel, cfg.max_decel,
                           cfg.max_subtrajectory_time, cfg.wait_time, self.choices)
        self.tracker.set_target(sub.path, sub.target_speed)
        return StepPlan(sub.end_x - cfg.waypoint_tolerance, sub.time_bound, sub.lane,
                        sub.follow_from_x, sub)

    def __call__(self, ego: EgoState) -> Controls:
        return self.tracker(ego.x, ego.y, ego.yaw, ego.speed)


class DirectControl:
    """One primitive of planner.DIRECT_PRIMITIVES held for ``direct_hold_time``."""

    def __init__(self, cfg: ScenarioConfig):
        self.cfg = cfg
        self.held: Controls = (0.0, 0.0, 0.0)

    def reset(self, speed: float) -> None:
        self.held = (0.0, 0.0, 0.0)

    def begin(self, option: int, choice: int, ego: EgoState, ego_lane: int) -> StepPlan:
        self.held = planner.DIRECT_PRIMITIVES[option][choice]
        # Option 0 keeps the lane, so it is judged for lane invasion from the start; a lane
        # change primitive is not judged at all.
        follow_lane, follow_from = (ego_lane, -math.inf) if option == 0 else (-1, math.inf)
        return StepPlan(math.inf, self.cfg.direct_hold_time, follow_lane, follow_from)

    def __call__(self, ego: EgoState) -> Controls:
        return self.held
