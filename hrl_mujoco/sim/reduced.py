"""The reduced rungs of the fidelity ladder: CommonRoad's single-track (ST) and kinematic (KS)
models behind the physics interface of hrl_mujoco/sim/physics.py.

``ReducedPhysics`` has ScenePhysics's reading and writing methods, so the env, task, traffic,
controllers, observation and rewards are the same code for every rung. What differs:

- the ego car: CommonRoad's ``vehicle_dynamics_st`` (linear tyres, their force mu C F_z alpha;
  a kinematic model below 0.1 m/s) or ``vehicle_dynamics_ks_cog`` (no tyres: the wheels roll
  where they point), from the ``vehiclemodels`` package, with the parameters the reference
  models of ``vehicle-check`` use (hrl_mujoco/sim/reference_models.py: CommonRoad's BMW 320i set
  with our car's mass, axle distances, yaw inertia and CoG height measured on the compiled
  MuJoCo model), integrated with RK4;
- the running gear in front of them, ours, the same limits as hrl_mujoco/sim/chassis.py: the
  steering servo (a first-order lag, the angle and rate limits), the pedals into a
  longitudinal acceleration (drive torque with the power limit, brake torque, rolling
  resistance). ST's tyres give at most mu g of it (the friction limit; with ABS the MuJoCo car
  brakes at 0.95 to 1.0 of mu g, vehicle-check), on the driven axles' share of the load when
  driving; KS has no tyres and no friction limit;
- the traffic cars: their velocity servo as a first-order lag with its force cap, no contacts;
- collisions: the footprints overlap (separating axes on the ego's rotated rectangle).

The scene's geometry comes from hrl_mujoco/sim/geometry.py (measured once per vehicle on a
small MuJoCo scene, shared by every layout and model); the lane-change scene itself is built
only to draw or read it (``model``, ``data``, ``sync_scene``, which writes the state into it
before a frame is rendered).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
from vehiclemodels.utils.vehicle_dynamics_ks_cog import vehicle_dynamics_ks_cog
from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

from hrl_mujoco.sim.geometry import car_geometry, scene_geometry
from hrl_mujoco.sim.physics import EgoState, ScenePhysics
from hrl_mujoco.sim.reference_models import commonroad_parameters
from hrl_mujoco.sim.road_friction import Patch, mu_at
from hrl_mujoco.sim.vehicle import G, VehicleParams

# The MuJoCo car's steering, identified by tune-pid (controllers/default_gains.json provenance:
# a 0.021 s lag after a 0.022 s dead time); one lag of their sum here.
STEER_LAG = 0.043  # s
# RK4 step: at most one control period. Measured on three slot-rule episodes against steps of
# 2 ms: the lateral position differs by at most 0.6 mm (benchmarks/results/design_facts.json).
MAX_SUBSTEP = 0.05  # s
# RK4 is stable for |lambda dt| < 2.8; ST's fastest mode (yaw and sideslip) has
# lambda ~ k / v, so its step is kept below STIFF_MARGIN v / k.
STIFF_MARGIN = 2.5
ST_LOW_SPEED = 0.1  # m/s, below it CommonRoad's ST is kinematic (not stiff)


def _rk4(f: Callable[[list[float]], list[float]], x: list[float], dt: float) -> list[float]:
    """One RK4 step on plain lists (numpy is slower at seven numbers)."""
    k1 = f(x)
    k2 = f([xi + 0.5 * dt * ki for xi, ki in zip(x, k1)])
    k3 = f([xi + 0.5 * dt * ki for xi, ki in zip(x, k2)])
    k4 = f([xi + dt * ki for xi, ki in zip(x, k3)])
    return [xi + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d)
            for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]


def footprints_overlap(ax: float, ay: float, yaw: float, half_l: float, half_w: float,
                       bx: float, by: float, b_half_l: float, b_half_w: float) -> bool:
    """A rectangle at (ax, ay) rotated by yaw against an axis-aligned one (separating axes)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = bx - ax, by - ay
    # Axes of the axis-aligned rectangle: x and y.
    if abs(dx) > b_half_l + half_l * abs(c) + half_w * abs(s):
        return False
    if abs(dy) > b_half_w + half_l * abs(s) + half_w * abs(c):
        return False
    # Axes of the rotated one: its heading and its normal.
    if abs(dx * c + dy * s) > half_l + b_half_l * abs(c) + b_half_w * abs(s):
        return False
    return abs(-dx * s + dy * c) <= half_w + b_half_l * abs(s) + b_half_w * abs(c)


class ReducedPhysics:
    """CommonRoad's ST or KS ego car and first-order traffic, read and written as ScenePhysics."""

    def __init__(self, lane_width: float, road_length: float, road_start: float,
                 physics_dt: float, vehicle: VehicleParams, control_period: float = 0.05,
                 target_lane_cars: int = 2, *, dynamics: str = "single_track"):
        """ScenePhysics's arguments, and which reduced model: 'single_track' or 'kinematic'."""
        if dynamics not in ("single_track", "kinematic"):
            raise ValueError(f"ReducedPhysics runs 'single_track' or 'kinematic', not "
                             f"{dynamics!r}")
        self.kinematic = dynamics == "kinematic"
        self.vehicle = vehicle
        self.dt = physics_dt
        geometry = scene_geometry(lane_width, road_length, road_start, physics_dt, vehicle,
                                  target_lane_cars)
        self.spec = geometry.spec
        self.traffic_lane_y = list(geometry.traffic_lane_y)
        self.ego_half_extents = geometry.ego_half_extents
        self.traffic_half_extents = list(geometry.traffic_half_extents)
        self.traffic_servo_time = geometry.traffic_servo_time
        self.wheel_radius = geometry.wheel_radius
        self.traffic_accel_cap = geometry.traffic_accel_cap
        self._rolling_torque = 4.0 * geometry.rolling_resistance  # N m, four wheels
        # The drawn scene, built when something first draws or reads it (rendering, tools).
        self._scene_args = (lane_width, road_length, road_start, physics_dt, vehicle,
                            control_period, target_lane_cars)
        self._scene: ScenePhysics | None = None
        self._mass_scale: float | None = None
        self._n = len(self.traffic_lane_y)
        self._ride = 0.0  # m, the chassis height as ScenePhysics.reset puts it (drawing)
        self._patches: tuple[Patch, ...] = ()
        self.set_conditions(1.0, 1.0)  # the model's own; the caller sets its conditions
        self.reset(0.0, [0.0] * self._n, [0.0] * self._n)

    # --- conditions -------------------------------------------------------------------------
    def set_conditions(self, tyre_friction: float, ego_mass_scale: float) -> None:
        """Friction (ST's tyres: their force mu C F_z alpha; the friction limit on the
        longitudinal acceleration) and the ego's chassis mass, as ScenePhysics's."""
        self._conditions = (tyre_friction, ego_mass_scale)
        if self._scene is not None:
            self._scene.set_conditions(tyre_friction, ego_mass_scale)
        if ego_mass_scale != self._mass_scale:
            self.car = car_geometry(self.vehicle, ego_mass_scale)
            self._mass_scale = ego_mass_scale
        self._base_mu = tyre_friction
        self._road_mu(tyre_friction)

    def set_friction_patches(self, patches: tuple[Patch, ...]) -> None:
        """Road friction patches (x_start [m], x_end [m], mu) over the base friction: ST takes
        the mu under its centre of gravity at the start of every advance (a control period in
        the env; one mu for both axles, as CommonRoad's ST has); KS has no friction limit, so
        they change nothing there."""
        self._patches = tuple(patches)
        self._road_mu(self._base_mu)

    def _road_mu(self, tyre_friction: float) -> None:
        """ST's tyres and the longitudinal limits on a road of friction ``tyre_friction``."""
        self.mu = tyre_friction
        p = commonroad_parameters(self.car)
        p.tire.p_dy1 *= tyre_friction  # ST: mu = p_dy1, C_S = -p_ky1 / p_dy1
        p.tire.p_ky1 *= tyre_friction
        p.longitudinal.a_max, p.longitudinal.v_switch = 1e3, 1e3  # our limits apply (below)
        p.longitudinal.v_min, p.longitudinal.v_max = 0.0, 1e3  # no reversing
        self.params = p
        car, v = self.car, self.vehicle
        wheelbase = car.a + car.b
        self.wheelbase = wheelbase
        self._accel_per_throttle = car.drive_torque / (car.mass * car.wheel_radius)
        self._decel_per_brake = car.brake_torque / (car.mass * car.wheel_radius)
        self._rolling_decel = self._rolling_torque / (car.mass * car.wheel_radius)
        front_load, rear_load = car.b / wheelbase, car.a / wheelbase
        driven = ((front_load if v.drive_front_share > 0.0 else 0.0)
                  + (rear_load if v.drive_front_share < 1.0 else 0.0))
        self._drive_cap = tyre_friction * G * driven
        self._brake_cap = tyre_friction * G
        # ST's fastest mode, lambda ~ k / v with k from the axles' cornering stiffness.
        c = -p.tire.p_ky1 * car.mass * G  # N/rad per unit load share
        cf, cr = c * front_load, c * rear_load
        self._stiffness = max((cf + cr) / car.mass,
                              (car.a ** 2 * cf + car.b ** 2 * cr) / car.yaw_inertia)

    # --- episode set-up ---------------------------------------------------------------------
    def reset(self, ego_speed: float, traffic_x: list[float], traffic_speed: list[float]) -> None:
        # ST state: x, y (CoG), steer, speed, yaw, yaw rate, slip angle; KS the first five.
        self._x = [0.0, 0.0, 0.0, float(ego_speed), 0.0, 0.0, 0.0]
        self._time = 0.0
        self._controls = (0.0, 0.0, 0.0)
        self._steer_cmd = 0.0
        self._spin_angle = 0.0
        self._tx = [float(x) for x in traffic_x]
        self._tv = [float(v) for v in traffic_speed]
        self._tcmd = list(self._tv)
        self._fault = False
        self._synced_at = None

    # --- reading ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._time

    @property
    def model(self) -> mujoco.MjModel:
        """The drawn scene's model (built on first use)."""
        return self._drawn_scene().model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo scene, with this model's state written in (for drawing and tools)."""
        self.sync_scene()
        return self._drawn_scene().data

    def ego(self) -> EgoState:
        x = self._x
        if self.kinematic:
            beta = math.atan(math.tan(x[2]) * self.car.b / self.wheelbase)
            yaw_rate = x[3] * math.cos(beta) * math.tan(x[2]) / self.wheelbase
        else:
            beta, yaw_rate = x[6], x[5]
        return EgoState(x=x[0], y=x[1], yaw=x[4], speed=x[3] * math.cos(beta),
                        lateral_speed=x[3] * math.sin(beta), yaw_rate=yaw_rate)

    def ego_height(self) -> float:
        return self._ride

    def steer_angle(self) -> float:
        return self._x[2]

    def traffic_x(self, i: int) -> float:
        return self._tx[i]

    def traffic_speed(self, i: int) -> float:
        return self._tv[i]

    def ego_car_contact(self) -> bool:
        """The ego's footprint (at its yaw) overlaps a traffic car's."""
        x = self._x
        half_l, half_w = self.ego_half_extents
        for i in range(self._n):
            b_half_l, b_half_w = self.traffic_half_extents[i]
            if footprints_overlap(x[0], x[1], x[4], half_l, half_w, self._tx[i],
                                  self.traffic_lane_y[i], b_half_l, b_half_w):
                return True
        return False

    def diverged(self) -> bool:
        return self._fault

    # --- writing ----------------------------------------------------------------------------
    def set_ego_controls(self, steer: float, throttle: float, brake: float) -> None:
        v = self.vehicle
        self._steer_cmd = max(-v.steer_max, min(v.steer_max, steer))
        self._controls = (steer, min(max(throttle, 0.0), 1.0), min(max(brake, 0.0), 1.0))

    def set_traffic_speed(self, i: int, speed: float) -> None:
        self._tcmd[i] = speed

    def step(self, nstep: int, observe: Callable[[], None] | None = None) -> None:
        """``nstep`` physics periods of ``physics_dt`` (``observe()`` after each when given)."""
        if observe is None:
            self._advance(nstep * self.dt)
            return
        for _ in range(nstep):
            self._advance(self.dt)
            observe()

    # --- the models -------------------------------------------------------------------------
    def _longitudinal(self, speed: float) -> float:
        """The pedals' longitudinal acceleration [m/s^2] at ``speed``."""
        _, throttle, brake = self._controls
        v = self.vehicle
        drive = throttle * self._accel_per_throttle
        if speed > v.power_speed:
            drive *= v.power_speed / speed  # the power limit (chassis.py, CommonRoad)
        resist = brake * self._decel_per_brake + self._rolling_decel
        if speed <= 1e-3:  # standing: brakes and rolling resistance hold, never push back
            resist = min(resist, drive)
        accel = drive - resist
        if not self.kinematic:
            accel = min(self._drive_cap, max(-self._brake_cap, accel))
        return accel

    def _steer_rate(self, steer: float) -> float:
        rate = (self._steer_cmd - steer) / STEER_LAG
        limit = self.vehicle.steer_rate_max
        return max(-limit, min(limit, rate))

    def _advance(self, seconds: float) -> None:
        if self._patches:
            mu = mu_at(self._patches, self._base_mu, self._x[0])
            if mu != self.mu:
                self._road_mu(mu)
        p = self.params
        speed = self._x[3]
        accel = self._longitudinal(speed)  # the pedals, held over the control period
        # The step's speeds run from here to about speed + accel * seconds; ST is stiffest at
        # the slowest of them above ST_LOW_SPEED (hard braking halves the speed within a
        # control period, and a start from standstill passes ST_LOW_SPEED within one).
        end = speed + accel * seconds
        if self.kinematic or max(speed, end) < ST_LOW_SPEED:
            n = math.ceil(seconds / MAX_SUBSTEP - 1e-9)
        else:
            slowest = max(min(speed, end), ST_LOW_SPEED)
            n = math.ceil(seconds / min(MAX_SUBSTEP, STIFF_MARGIN * slowest / self._stiffness)
                          - 1e-9)
        dt = seconds / n

        if self.kinematic:
            def f(x):
                return vehicle_dynamics_ks_cog(x, [self._steer_rate(x[2]), accel], p)
            state = self._x[:5]
        else:
            def f(x):
                return vehicle_dynamics_st(x, [self._steer_rate(x[2]), accel], p)
            state = self._x
        for _ in range(n):
            state = _rk4(f, state, dt)
            # Stopped: CommonRoad's constraint stops the input, not the step past zero.
            state[3] = max(state[3], 0.0)
        if self.kinematic:
            state = state + self._x[5:]
        if not all(math.isfinite(v) for v in state):
            self._fault = True
        self._x = state
        self._spin_angle += 0.5 * (speed + state[3]) * seconds / self.wheel_radius
        for i in range(self._n):
            self._traffic_step(i, seconds)
        self._time += seconds

    def _traffic_step(self, i: int, seconds: float) -> None:
        """The velocity servo: a first-order lag of the servo's time constant, capped."""
        v = self._tv[i]
        cap = self.traffic_accel_cap
        accel = max(-cap, min(cap, (self._tcmd[i] - v) / self.traffic_servo_time))
        v_new = max(0.0, v + accel * seconds)
        self._tx[i] += 0.5 * (v + v_new) * seconds
        self._tv[i] = v_new

    # --- drawing ----------------------------------------------------------------------------
    def _drawn_scene(self) -> ScenePhysics:
        """The MuJoCo scene this model's state is drawn in, under its current conditions."""
        if self._scene is None:
            self._scene = ScenePhysics(*self._scene_args)
            self._scene.set_conditions(*self._conditions)
            # At rest with the traffic far away, as ScenePhysics.car_geometry leaves a scene:
            # mj_forward places the cameras and lights, which show_state's kinematics keeps.
            self._scene.reset(0.0, [1e4 + 10.0 * i for i in range(self._n)], [0.0] * self._n)
        return self._scene

    def sync_scene(self) -> None:
        """Writes the state into the MuJoCo scene (poses only) for rendering."""
        if self._synced_at == self._time:
            return
        self._drawn_scene().show_state(self._x[0], self._x[1], self._x[4], self._x[2],
                                       self._spin_angle, self._tx, self._time)
        self._synced_at = self._time
