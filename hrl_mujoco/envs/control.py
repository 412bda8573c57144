"""The controllers: how a decoded (option, choice) becomes actuator commands.

A controller turns the decision into a ``StepPlan`` (when the step ends, which lane must be
held) and then into (steer, throttle, brake) once per control period: ``WaypointControl`` plans
a sub-trajectory (hrl_mujoco/envs/planner.py) and tracks it with the PID pair, ``MPCControl``
tracks the same sub-trajectory with model predictive control (the config's
``controller='mpc'``), ``DirectControl`` holds one of the direct-control primitives (the
paper's hDDQN row). ``make_controller`` picks the one the config names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrl_mujoco.controllers.gains import ControllerGains, gains_label, vehicle_gains_path
from hrl_mujoco.controllers.mpc import (
    MPCLimits,
    MPCTracker,
    MPCWeights,
    TrackingMPC,
    models_from_provenance,
)
from hrl_mujoco.controllers.tracking import WaypointTracker
from hrl_mujoco.envs import planner
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.sim.physics import EgoState

Controls = tuple[float, float, float]  # steer [rad], throttle [0..1], brake [0..1]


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

    predicted_path = None  # a PID has no plan to show (MPCControl's: its predicted path)

    def __init__(self, cfg: ScenarioConfig, gains: ControllerGains):
        self.cfg = cfg
        self.gains = gains
        self.tracker: WaypointTracker | MPCTracker = self._tracker(cfg, gains)
        self.choices = cfg.choices

    def _tracker(self, cfg: ScenarioConfig, gains: ControllerGains
                 ) -> WaypointTracker | MPCTracker:
        ctl = cfg.control
        return WaypointTracker(gains, ctl.control_period, ctl.max_accel, ctl.max_decel,
                               ctl.lookahead_time, ctl.lookahead_min, ctl.max_jerk,
                               heading_gain_speed=ctl.heading_gain_speed)

    def reset(self, speed: float) -> None:
        self.tracker.reset(speed)

    def step_info(self) -> dict[str, Any]:
        """Figures of the last environment step for its ``info`` (none for the PID)."""
        return {}

    def begin(self, option: int, choice: int, ego: EgoState, ego_lane: int) -> StepPlan:
        cfg = self.cfg
        sub = planner.plan(option, choice, ego.x, ego.y, ego.speed, ego_lane, cfg.road.target_lane,
                           cfg.road.lane_width, cfg.control.max_accel, cfg.control.max_decel,
                           cfg.control.max_subtrajectory_time, cfg.control.wait_time, self.choices)
        self.tracker.set_target(sub.path, sub.target_speed)
        return StepPlan(sub.end_x - cfg.control.waypoint_tolerance, sub.time_bound, sub.lane,
                        sub.follow_from_x, sub)

    def __call__(self, ego: EgoState) -> Controls:
        return self.tracker(ego.x, ego.y, ego.yaw, ego.speed)


def mpc_limits(cfg: ScenarioConfig) -> MPCLimits:
    """The MPC's command limits of a scenario (also what evaluation counts violations of)."""
    steer = cfg.vehicle_params.steer_max if cfg.mpc.steer_max is None else cfg.mpc.steer_max
    return MPCLimits(steer, cfg.mpc.steer_rate_max, cfg.mpc.accel_max, cfg.mpc.decel_max,
                     cfg.mpc.jerk_max)


class MPCControl(WaypointControl):
    """The same waypoints and speed reference, tracked by model predictive control
    (controllers/mpc.py) built from the plants identified in the gains file's provenance."""

    tracker: MPCTracker

    def _tracker(self, cfg: ScenarioConfig, gains: ControllerGains) -> MPCTracker:
        vehicle = cfg.vehicle_params
        # The brake's gain: its torque at the wheels' radius on the car's mass.
        brake_gain = vehicle.brake_torque / (vehicle.wheel_radius * vehicle.mass)
        speed, steering = models_from_provenance(gains.provenance, vehicle.b, brake_gain)
        weights = MPCWeights(cfg.mpc.weight_lateral, cfg.mpc.weight_heading,
                             cfg.mpc.weight_steer, cfg.mpc.weight_steer_rate,
                             cfg.mpc.weight_speed, cfg.mpc.weight_accel, cfg.mpc.weight_jerk)
        mpc = TrackingMPC(speed, steering, weights, mpc_limits(cfg), cfg.mpc.sample_period,
                          cfg.mpc_steps)
        return MPCTracker(mpc, cfg.control.control_period, cfg.control.max_accel, cfg.control.max_decel, cfg.control.max_jerk,
                          cfg.control.lookahead_time, cfg.control.lookahead_min)

    @property
    def predicted_path(self):
        """(N + 1, 2) x, y [m] of the last plan (None after a fallback)."""
        return self.tracker.predicted

    def step_info(self) -> dict[str, Any]:
        """Solves, failed solves (fallbacks) and solve times [ms] (wall and CPU) since the
        last call."""
        t = self.tracker
        wall, cpu = t.solve_seconds, t.solve_cpu_seconds
        fallbacks = t.fallbacks
        t.solve_seconds, t.solve_cpu_seconds, t.fallbacks = [], [], 0
        return {"mpc_solves": len(wall), "mpc_fallbacks": fallbacks,
                "mpc_solve_ms": [1e3 * s for s in wall],
                "mpc_solve_cpu_ms": [1e3 * s for s in cpu]}


class DirectControl:
    """One primitive of planner.DIRECT_PRIMITIVES held for ``direct_hold_time``."""

    predicted_path = None

    def __init__(self, cfg: ScenarioConfig):
        self.cfg = cfg
        self.held: Controls = (0.0, 0.0, 0.0)

    def reset(self, speed: float) -> None:
        self.held = (0.0, 0.0, 0.0)

    def begin(self, option: int, choice: int, ego: EgoState, ego_lane: int) -> StepPlan:
        self.held = planner.DIRECT_PRIMITIVES[option][choice]
        # No lane to judge per step: the env judges direct control's lane keeping over the
        # whole episode (task.LaneKeepingWatch), whichever primitive is held.
        return StepPlan(math.inf, self.cfg.control.direct_hold_time, -1, math.inf)

    def __call__(self, ego: EgoState) -> Controls:
        return self.held

    def step_info(self) -> dict[str, Any]:
        return {}


def make_controller(cfg: ScenarioConfig, gains: ControllerGains | None
                    ) -> WaypointControl | MPCControl | DirectControl:
    """The controller the config names: direct control's primitives, or the waypoints'
    tracker (the PID pair or the MPC built from ``gains``' identified plants)."""
    if cfg.control.mode == "direct":
        return DirectControl(cfg)
    if gains is None:
        raise ValueError("waypoint control needs PID gains (a gains file)")
    return (MPCControl if cfg.control.controller == "mpc" else WaypointControl)(cfg, gains)


def gains_path(cfg: ScenarioConfig) -> str | Path | None:
    """The PID gains file a config runs with: the config's ``gains``, else the vehicle's own
    tuned file when it has one, else today's car's; None under direct control, which uses no
    gains."""
    if cfg.control.mode != "pid":
        return None
    return cfg.control.gains or vehicle_gains_path(cfg.vehicle.name)


def gains_file(cfg: ScenarioConfig) -> str | None:
    """``gains_path`` as run files record it (``gains_label``)."""
    path = gains_path(cfg)
    return None if path is None else gains_label(path)
