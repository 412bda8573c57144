"""The reduced rungs of the fidelity ladder on a road network scene: CommonRoad's single-track
(ST) or kinematic (KS) ego car among the recorded obstacles of a scenario file.

``NetworkReducedPhysics`` has NetworkPhysics's interface (hrl_mujoco/sim/road_network.py), so
the CommonRoad env, its tracking, events, observation and measures are the same code for every
rung. What differs from the MuJoCo scene:

- the ego car: ReducedPhysics's models and running gear (hrl_mujoco/sim/reduced.py, the same
  code: CommonRoad's ``vehicle_dynamics_st`` or ``vehicle_dynamics_ks_cog`` with the car's
  measured geometry, the steering lag, the pedals into a longitudinal acceleration, RK4), its
  state started at the planning problem's pose, speed and yaw rate (KS has no yaw-rate state:
  its yaw rate follows from the steering angle, 0 at the start);
- the obstacles: the same replay table as the MuJoCo scene (``ObstacleReplay``), read at the
  physics step reached;
- collisions: the ego's footprint overlaps an obstacle's (separating axes, ``footprints_overlap``
  in the obstacle's frame), checked when asked (the env: after every control period);
- the MuJoCo scene of the file is built only to draw the state (``model``, ``data``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from hrl_mujoco.sim.geometry import car_geometry, scene_geometry
from hrl_mujoco.sim.physics import EgoState
from hrl_mujoco.sim.reduced import ReducedPhysics, footprints_overlap
from hrl_mujoco.sim.road_network import NetworkPhysics, NetworkSceneSpec, ObstacleReplay
from hrl_mujoco.sim.vehicle import DEFAULT, VehicleParams

REDUCED_DYNAMICS = ("single_track", "kinematic")


class NetworkReducedPhysics(ReducedPhysics):
    """CommonRoad's ST or KS ego car in a road network scene, read and written as
    NetworkPhysics."""

    def __init__(self, spec: NetworkSceneSpec, vehicle: VehicleParams = DEFAULT,
                 control_period: float = 0.05, *, dynamics: str = "single_track"):
        if dynamics not in REDUCED_DYNAMICS:
            raise ValueError(f"NetworkReducedPhysics runs 'single_track' or 'kinematic', not "
                             f"{dynamics!r}")
        # ReducedPhysics.__init__ builds the lane-change layout; the network scene sets what
        # its models read here instead.
        self.kinematic = dynamics == "kinematic"
        self.dynamics = dynamics
        self.vehicle = vehicle
        self.spec = spec
        self.dt = spec.timestep
        self._control_period = control_period
        geometry = scene_geometry(3.5, 20.0, -10.0, spec.timestep, vehicle, 1)
        self.ego_half_extents = geometry.ego_half_extents
        self.wheel_radius = geometry.wheel_radius
        self._rolling_torque = 4.0 * geometry.rolling_resistance  # N m, four wheels
        self._n = 0  # no lane-change traffic: the obstacles are the replay's
        self._tx: list[float] = []
        self._tv: list[float] = []
        self._tcmd: list[float] = []
        self._patches = ()
        self._ride = 0.0
        self._mass_scale = 1.0
        self.car = car_geometry(vehicle, 1.0)
        self._half = np.array([[0.5 * o.length, 0.5 * o.width] for o in spec.obstacles]
                              ).reshape(-1, 2)
        self._reach = (float(np.hypot(*self.ego_half_extents))
                       + (np.hypot(self._half[:, 0], self._half[:, 1]) if len(self._half)
                          else np.zeros(0)))
        self._scene: NetworkPhysics | None = None
        self.replay: ObstacleReplay | None = None
        self._step_index = 0
        self.set_conditions(1.0)
        self._start(0.0, 0.0, 0.0, 0.0, 0.0)

    # --- conditions and episode set-up ------------------------------------------------------
    def set_conditions(self, tyre_friction: float, ego_mass_scale: float = 1.0) -> None:
        """Road-tyre friction: ST's tyres and the longitudinal limits (ReducedPhysics's);
        ego_mass_scale 1 only, as on the MuJoCo network scene."""
        if ego_mass_scale != 1.0:
            raise ValueError("ego_mass_scale must be 1 on a road network scene")
        self._conditions = (tyre_friction, 1.0)
        if self._scene is not None:
            self._scene.set_conditions(tyre_friction)
        self._base_mu = tyre_friction
        self._road_mu(tyre_friction)

    def _start(self, x: float, y: float, yaw: float, speed: float, yaw_rate: float) -> None:
        # ST state: x, y (CoG), steer, speed, yaw, yaw rate, slip angle; KS the first five.
        self._x = [float(x), float(y), 0.0, float(speed), float(yaw),
                   0.0 if self.kinematic else float(yaw_rate), 0.0]
        self._time = 0.0
        self._controls = (0.0, 0.0, 0.0)
        self._steer_cmd = 0.0
        self._spin_angle = 0.0
        self._fault = False
        self._synced_at = None
        self._step_index = 0

    def reset(self, x: float, y: float, yaw: float, speed: float, yaw_rate: float,  # type: ignore[override]
              replay: ObstacleReplay) -> None:
        """The ego at (x, y) [m] heading ``yaw`` [rad] at ``speed`` [m/s] and ``yaw_rate``
        [rad/s] (ST; KS starts with its wheels straight), the obstacles at their first replayed
        poses, time 0."""
        self.replay = replay
        self._start(x, y, yaw, speed, yaw_rate)

    # --- stepping ---------------------------------------------------------------------------
    def step(self, nstep: int, observe: Callable[[], None] | None = None) -> None:
        """``nstep`` physics periods (one RK4 advance of them all without ``observe``); the
        obstacles at the replay's step reached."""
        if observe is None:
            self._advance(nstep * self.dt)
            self._step_index += nstep
            return
        for _ in range(nstep):
            self._advance(self.dt)
            self._step_index += 1
            observe()

    # --- reading ----------------------------------------------------------------------------
    @property
    def step_index(self) -> int:
        return self._step_index

    def _replay_row(self) -> int:
        return min(self._step_index, self.replay.steps - 1)

    def obstacle_pose(self, k: int) -> tuple[float, float, float]:
        """x, y [m] and yaw [rad] of obstacle ``k`` now (its replayed pose)."""
        r, i = self.replay, self._replay_row()
        return float(r.x[i, k]), float(r.y[i, k]), float(r.yaw[i, k])

    def obstacle_contact_in_step(self) -> int | None:
        """The obstacle the ego's footprint overlaps now (a reduced model's ego does not bounce
        off: an overlap begun in a step lasts to its end), else None."""
        return self.ego_obstacle_contact()

    def contact_state(self) -> tuple[EgoState, int] | None:
        """None: a reduced model's contact is judged at the present state."""
        return None

    def ego_obstacle_contact(self) -> int | None:
        """The index of an obstacle whose footprint the ego's overlaps, else None."""
        r = self.replay
        if r is None or not len(self._half):
            return None
        i = self._replay_row()
        x, y, yaw = self._x[0], self._x[1], self._x[4]
        near = r.present[i] & (np.hypot(r.x[i] - x, r.y[i] - y) <= self._reach)
        half_l, half_w = self.ego_half_extents
        for k in np.flatnonzero(near).tolist():
            ox, oy, oyaw = float(r.x[i, k]), float(r.y[i, k]), float(r.yaw[i, k])
            c, s = math.cos(oyaw), math.sin(oyaw)
            dx, dy = x - ox, y - oy  # the ego in the obstacle's frame
            if footprints_overlap(c * dx + s * dy, -s * dx + c * dy, yaw - oyaw, half_l,
                                  half_w, 0.0, 0.0, *self._half[k].tolist()):
                return k
        return None

    # --- drawing ----------------------------------------------------------------------------
    def _drawn_scene(self) -> NetworkPhysics:  # type: ignore[override]
        """The file's MuJoCo scene this model's state is drawn in (built on first use)."""
        if self._scene is None:
            self._scene = NetworkPhysics(self.spec, self.vehicle, self._control_period)
            self._scene.set_conditions(self._conditions[0])
            mujoco.mj_forward(self._scene.model, self._scene.data)
        return self._scene

    def sync_scene(self) -> None:
        """Writes the state into the MuJoCo scene (poses only) for rendering."""
        if self._synced_at == (self._time, self._step_index):
            return
        x = self._x
        self._drawn_scene().show_state(x[0], x[1], x[4], x[2], self._spin_angle, self.replay,
                                       self._step_index, self._time)
        self._synced_at = (self._time, self._step_index)


def network_physics(spec: NetworkSceneSpec, vehicle: VehicleParams, control_period: float,
                    dynamics: str = "mujoco") -> NetworkPhysics | NetworkReducedPhysics:
    """The physics of a road network scene for a vehicle model: 'mujoco' (NetworkPhysics),
    'single_track' or 'kinematic' (NetworkReducedPhysics)."""
    if dynamics == "mujoco":
        return NetworkPhysics(spec, vehicle, control_period)
    return NetworkReducedPhysics(spec, vehicle, control_period, dynamics=dynamics)
