"""The physics interface every vehicle model implements: the MuJoCo scene (ScenePhysics,
hrl_mujoco/sim/physics.py) and CommonRoad's reduced models (ReducedPhysics,
hrl_mujoco/sim/reduced.py). The env, the task, the controllers and outside tools
(``env.unwrapped.physics``) use this and nothing else; a new model (another road network, a
multi-body model) plugs in by implementing it.

Both take the same constructor arguments (``make_physics`` in hrl_mujoco/envs/lane_change.py
builds either): lane_width [m], road_length [m], road_start [m], physics_dt [s], vehicle
(VehicleParams), control_period [s], target_lane_cars; the reduced models add ``dynamics``
('single_track' or 'kinematic').

Beside it, the interface of a road network scene's recorded traffic (``RecordedTraffic``):
ReplayTraffic and ReactiveTraffic (hrl_mujoco/sim/recorded_traffic.py) fill the pose tables
that NetworkPhysics and NetworkReducedPhysics read before each physics step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np

from hrl_mujoco.mjcf_scenes import SceneSpec
from hrl_mujoco.sim.physics import EgoState
from hrl_mujoco.sim.recorded_traffic import EgoFootprint
from hrl_mujoco.sim.road_network import ObstacleReplay
from hrl_mujoco.sim.vehicle import VehicleParams


@runtime_checkable
class VehiclePhysics(Protocol):
    """The ego car, the traffic cars and the scene they drive in, read and written by name."""

    vehicle: VehicleParams
    spec: SceneSpec  # the scene's geometry: road edges, lanes, cars
    model: mujoco.MjModel  # the drawn (and, for ScenePhysics, simulated) scene
    traffic_lane_y: list[float]  # m, each traffic car's lane centre
    ego_half_extents: tuple[float, float]  # m, half length and half width of the footprint
    traffic_half_extents: list[tuple[float, float]]  # m, the same per traffic car
    traffic_servo_time: float  # s, the traffic cars' velocity servo lag
    wheel_radius: float  # m

    # --- episode set-up and conditions ------------------------------------------------------
    def reset(self, ego_speed: float, traffic_x: list[float],
              traffic_speed: list[float]) -> None: ...

    def set_conditions(self, tyre_friction: float, ego_mass_scale: float) -> None: ...

    def set_friction_patches(self, patches: tuple[tuple[float, float, float], ...]) -> None: ...

    # --- commands and stepping --------------------------------------------------------------
    def set_ego_controls(self, steer: float, throttle: float, brake: float) -> None: ...

    def set_traffic_speed(self, i: int, speed: float) -> None: ...

    def step(self, nstep: int, observe: Callable[[], None] | None = None) -> None: ...

    # --- reading the state ------------------------------------------------------------------
    @property
    def time(self) -> float: ...

    @property
    def data(self) -> mujoco.MjData: ...

    def ego(self) -> EgoState: ...

    def ego_height(self) -> float: ...

    def steer_angle(self) -> float: ...

    def traffic_x(self, i: int) -> float: ...

    def traffic_speed(self, i: int) -> float: ...

    def ego_car_contact(self) -> bool: ...

    def diverged(self) -> bool: ...

    def sync_scene(self) -> None: ...


@runtime_checkable
class RecordedTraffic(Protocol):
    """A scene's recorded vehicles as the pose table the physics reads. Each takes
    ``(obstacles, physics_dt, steps)``: the recorded tracks, the physics step [s] and the
    table's number of rows."""

    def reset(self) -> ObstacleReplay:
        """The table for a new episode: the recording in every row; the physics reads it."""
        ...

    def advance(self, step_index: int, nstep: int, ego: EgoFootprint) -> None:
        """Rows step_index+1 .. step_index+nstep from the state at row ``step_index``, where
        the ego is ``ego``; called before the physics steps through them."""
        ...

    def speeds(self) -> np.ndarray:
        """steps x obstacles speeds [m/s] along their paths; rows up to ``rows_valid_until``
        hold."""
        ...

    @property
    def rows_valid_until(self) -> int:
        """The last row written for this episode (the table's last for a replay)."""
        ...
