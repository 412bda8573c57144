"""The one accessor layer between the environment and MuJoCo.

Every MuJoCo id is looked up by name once, in the constructor; the rest of the package reads
and writes the physics state through this class's methods (scalars and small tuples, cheap in
the step loop). This is also the public physics handle for outside tools (scripted manoeuvres,
validation scripts): ``env.unwrapped.physics`` with ``reset``, ``set_ego_controls``, ``step``,
``ego``, ``time``, ``model``, ``data`` and ``set_conditions`` keeps these names.

The driver's commands go through the car's running gear (hrl_mujoco/sim/chassis.py: steering and
drive limits, brakes and ABS, tyre stiffness), which ``step`` updates before it steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hrl_mujoco.mjcf_scenes import WHEELS, SceneSpec, TrafficCarSpec, build_model
from hrl_mujoco.sim.chassis import Chassis
from hrl_mujoco.sim.reference_models import CarGeometry
from hrl_mujoco.sim.road_friction import Patch, WheelRoad
from hrl_mujoco.sim.vehicle import DEFAULT, VehicleParams

EDGE_MARGIN = 0.5  # m: a wheel this much beyond its reach in a control period still counts


def traffic_names(target_lane_cars: int = 2) -> tuple[str, ...]:
    """The obstacle, then the target-lane cars car_a, car_b, car_c, ..."""
    return ("obstacle",) + tuple(f"car_{chr(ord('a') + k)}" for k in range(target_lane_cars))


@dataclass
class EgoState:
    x: float  # m, car origin (the centre of gravity projected on the ground) along the road
    y: float  # m, lateral position (0 = ego lane centre)
    yaw: float  # rad, heading (0 = along the road)
    speed: float  # m/s, forward speed of the centre of mass in the car frame
    lateral_speed: float  # m/s, sideways speed of the centre of mass in the car frame
    yaw_rate: float  # rad/s


def pose_ego(model: mujoco.MjModel, data: mujoco.MjData, qpos: int, steer_qpos: list[int],
             x: float, y: float, yaw: float, steer: float, spin_angle: float) -> None:
    """Write the ego's pose into ``data.qpos`` (free joint at ``qpos``) for drawing: at (x, y,
    yaw) at its reset height, the front wheels at ``steer`` [rad], every wheel turned by
    ``spin_angle`` [rad]."""
    data.qpos[qpos:qpos + 3] = (x, y, 0.0)
    data.qpos[qpos + 3:qpos + 7] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
    for adr in steer_qpos:
        data.qpos[adr] = steer
    for w in WHEELS:
        data.qpos[model.joint(f"ego/{w}_spin").qposadr[0]] = spin_angle


def read_ego(model: mujoco.MjModel, data: mujoco.MjData, qpos: int, qvel: int, root: int
             ) -> EgoState:
    """The ego's state from its free joint (at qpos / qvel) and its body tree (root)."""
    # Plain Python floats (as in chassis.py): numpy scalars cost more and round the same.
    px, py, _, w, x, y, z = data.qpos[qpos:qpos + 7].tolist()
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    c, s = math.cos(yaw), math.sin(yaw)
    # The centre of mass's velocity: the chassis origin's pitches with the body.
    mujoco.mj_subtreeVel(model, data)
    vx, vy = data.subtree_linvel[root, :2].tolist()
    # The free joint's angular velocity is in the body frame; for a car on flat ground its
    # z component is the yaw rate.
    return EgoState(x=px, y=py, yaw=yaw, speed=c * vx + s * vy,
                    lateral_speed=-s * vx + c * vy, yaw_rate=float(data.qvel[qvel + 5]))


class ScenePhysics:
    """MjModel + MjData of the lane-change scene, read and written by name."""

    def __init__(self, lane_width: float, road_length: float, road_start: float,
                 physics_dt: float, vehicle: VehicleParams = DEFAULT,
                 control_period: float = 0.05, target_lane_cars: int = 2):
        self.vehicle = vehicle
        names = self.traffic_names = traffic_names(target_lane_cars)
        self.spec = SceneSpec(road_length=road_length, road_start=road_start,
                              lane_width=lane_width, timestep=physics_dt,
                              ego=vehicle.car_spec(),
                              traffic=(TrafficCarSpec(names[0], 0, parked=True),
                                       *(TrafficCarSpec(n, 1) for n in names[1:])))
        self.model = build_model(self.spec)
        self.data = mujoco.MjData(self.model)
        m = self.model
        ego_joint = m.joint("ego/ego_root/")
        self._ego_qpos = int(ego_joint.qposadr[0])
        self._ego_qvel = int(ego_joint.dofadr[0])
        self._traffic_qpos = [int(m.joint(f"{n}/drive").qposadr[0]) for n in names]
        self._traffic_qvel = [int(m.joint(f"{n}/drive").dofadr[0]) for n in names]
        self._traffic_act = [int(m.actuator(f"{n}/speed").id) for n in names]
        self.traffic_lane_y = [self.spec.lane_center(c.lane) for c in self.spec.traffic]
        self._ego_root = int(m.body("ego/").id)
        self._ego_geoms = frozenset(
            g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == self._ego_root)
        self._car_geoms = frozenset(
            int(m.geom(f"{n}/chassis").id) for n in names)
        self._fault_warnings = np.array([
            mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_CONTACTFULL,
            mujoco.mjtWarning.mjWARN_CNSTRFULL], dtype=int)
        self._tyre_geoms = [int(m.geom(f"ego/{w}_tyre").id) for w in WHEELS]
        self._tyre_pairs = [int(m.pair(f"tyre_{w}").id) for w in WHEELS]
        self._spin_dofs = [int(m.joint(f"ego/{w}_spin").dofadr[0]) for w in WHEELS]
        self._steer_qpos = [int(m.joint(f"ego/{w}_steer").qposadr[0]) for w in WHEELS[:2]]
        self.wheel_radius = float(m.geom_size[self._tyre_geoms[2], 0])  # m, rear tyre
        # Footprints (half extents in x and y, m) from the chassis boxes of the model.
        self.ego_half_extents = tuple(float(v) for v in m.geom("ego/chassis_body").size[:2])
        self.traffic_half_extents = [tuple(float(v) for v in m.geom(f"{n}/chassis").size[:2])
                                     for n in names]
        # A traffic car's speed servo (traffic_car.xml): its time constant [s], mass / kv, and
        # the acceleration its force cap allows [m/s^2].
        act, mass = self._traffic_act[1], float(m.body_subtreemass[m.body(f"{names[1]}/").id])
        self.traffic_servo_time = mass / float(m.actuator_gainprm[act, 0])
        self.traffic_accel_cap = float(m.actuator_forcerange[act, 1]) / mass
        front = m.body("ego/front_left_knuckle").pos[0]
        rear = m.body("ego/rear_left_knuckle").pos[0]
        self.wheelbase = float(front - rear)  # m
        self._ground = int(m.geom("ground").id)
        self._chassis = int(m.body("ego/chassis").id)
        self._chassis_mass = float(m.body_mass[self._chassis])
        self._chassis_inertia = m.body_inertia[self._chassis].copy()
        self.chassis = Chassis(m, self.data, vehicle, control_period)
        self.road = WheelRoad(m, self.data)  # friction patches (road_friction.py)
        self._controls = (0.0, 0.0, 0.0)  # steer, throttle, brake as commanded
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._root_linvel = self.data.subtree_linvel[self._ego_root]

    # --- conditions -------------------------------------------------------------------------
    def set_conditions(self, tyre_friction: float, ego_mass_scale: float) -> None:
        """Road-tyre friction (the tyre contact pairs; the geoms too, for any other contact)
        and ego chassis mass and inertia as a factor of the model's. Takes effect at the next
        step."""
        m = self.model
        for g in (self._ground, *self._tyre_geoms):
            m.geom_friction[g, 0] = tyre_friction
        for p in self._tyre_pairs:
            m.pair_friction[p, :2] = tyre_friction
        self.chassis.set_road(tyre_friction)
        self.road.set_road(self.road.patches, tyre_friction)
        mass = self._chassis_mass * ego_mass_scale
        if mass != m.body_mass[self._chassis]:
            m.body_mass[self._chassis] = mass
            m.body_inertia[self._chassis] = self._chassis_inertia * ego_mass_scale
            # Derived constants (subtree masses, so the centre of mass and its velocity, and the
            # actuators' reference accelerations) were computed for the compiled masses.
            mujoco.mj_setConst(m, self.data)
            self.chassis.forget_contacts()

    def set_friction_patches(self, patches: tuple[Patch, ...]) -> None:
        """Road friction patches (x_start [m], x_end [m], mu) over set_conditions's
        ``tyre_friction``: each tyre's contact takes the mu under its wheel before every
        physics step of a control period in which a wheel can reach a patch's edge, else once
        at its start (road_friction.py). Takes effect at the next step."""
        self.road.set_road(patches, self.road.base)
        if not patches:  # every wheel on the base friction again
            self.model.pair_friction[self._tyre_pairs, :2] = self.road.base
            self.chassis.set_road(self.road.base)

    # --- episode set-up ---------------------------------------------------------------------
    def reset(self, ego_speed: float, traffic_x: list[float], traffic_speed: list[float]) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q, v = self._ego_qpos, self._ego_qvel
        d.qpos[q:q + 3] = (0.0, 0.0, 0.0)
        d.qpos[q + 3:q + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[v] = ego_speed
        for dof in self._spin_dofs:
            d.qvel[dof] = ego_speed / self.wheel_radius
        for i, (x, s) in enumerate(zip(traffic_x, traffic_speed)):
            d.qpos[self._traffic_qpos[i]] = x
            d.qvel[self._traffic_qvel[i]] = s
            d.ctrl[self._traffic_act[i]] = s
        self._controls = (0.0, 0.0, 0.0)
        self.chassis.reset()
        self.road.forget()
        mujoco.mj_forward(m, d)

    def car_geometry(self) -> CarGeometry:
        """Mass, axle distances, yaw inertia and CoG height of the ego car as the compiled model
        (with the current mass scale) has them, at rest; what the reference and reduced models
        take. Leaves the scene reset."""
        m, d = self.model, self.data
        n = len(self._traffic_qpos)
        self.reset(0.0, [1e4 + 10.0 * i for i in range(n)], [0.0] * n)  # traffic far away
        root = self._ego_root
        com = d.subtree_com[root].copy()
        x_front = float(d.xpos[m.body("ego/front_left_knuckle").id][0])
        x_rear = float(d.xpos[m.body("ego/rear_left_knuckle").id][0])
        yaw_inertia = 0.0
        for body in range(m.nbody):
            if m.body_rootid[body] != root:
                continue
            rot = d.ximat[body].reshape(3, 3)
            inertia = rot @ np.diag(m.body_inertia[body]) @ rot.T
            r = d.xipos[body] - com
            yaw_inertia += inertia[2, 2] + m.body_mass[body] * (r[0] ** 2 + r[1] ** 2)
        v = self.vehicle
        return CarGeometry(mass=float(m.body_subtreemass[root]), a=x_front - float(com[0]),
                           b=float(com[0]) - x_rear, yaw_inertia=float(yaw_inertia),
                           cg_height=float(com[2]), wheel_radius=self.wheel_radius,
                           brake_torque=v.brake_torque, brake_front_share=v.brake_front_share,
                           drive_torque=v.drive_torque, drive_front_share=v.drive_front_share,
                           power_speed=v.power_speed)

    def sync_scene(self) -> None:
        """Nothing to do: the MuJoCo state is the scene that rendering draws."""

    def show_state(self, x: float, y: float, yaw: float, steer: float, spin_angle: float,
                   traffic_x: list[float], time: float) -> None:
        """Poses only, for drawing a state that another model computed (reduced_physics.py):
        the ego at (x, y, yaw) at its reset height, the front wheels at ``steer`` [rad], every
        wheel turned by ``spin_angle`` [rad], the traffic cars at ``traffic_x``."""
        m, d = self.model, self.data
        pose_ego(m, d, self._ego_qpos, self._steer_qpos, x, y, yaw, steer, spin_angle)
        for adr, tx in zip(self._traffic_qpos, traffic_x):
            d.qpos[adr] = tx
        d.time = time
        mujoco.mj_kinematics(m, d)

    # --- reading ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def ego(self) -> EgoState:
        # read_ego's arithmetic on views made once (the arrays keep their memory).
        q = self._ego_qpos
        px, py, _, w, x, y, z = self._qpos[q:q + 7].tolist()
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        c, s = math.cos(yaw), math.sin(yaw)
        mujoco.mj_subtreeVel(self.model, self.data)
        vx, vy = self._root_linvel[:2].tolist()
        return EgoState(x=px, y=py, yaw=yaw, speed=c * vx + s * vy,
                        lateral_speed=-s * vx + c * vy,
                        yaw_rate=float(self._qvel[self._ego_qvel + 5]))

    def ego_height(self) -> float:
        return float(self._qpos[self._ego_qpos + 2])

    def steer_angle(self) -> float:
        """Mean front-wheel angle [rad], as the wheels are (after the steering servo)."""
        return 0.5 * float(self._qpos[self._steer_qpos[0]] + self._qpos[self._steer_qpos[1]])

    def wheel_spins(self) -> list[float]:
        """Spin rates [rad/s] of the four wheels (WHEELS order; positive rolls forward)."""
        return [float(self._qvel[dof]) for dof in self._spin_dofs]

    def tyre_normal_forces(self) -> list[float]:
        """Normal force [N] of each tyre's ground contact (0 while it is in the air)."""
        d, out = self.data, [0.0] * 4
        slots = {g: k for k, g in enumerate(self._tyre_geoms)}
        for i in range(min(d.ncon, 8)):
            k = slots.get(int(d.contact.geom[i, 1]), -1)
            adr = int(d.contact.efc_address[i])
            if k >= 0 and adr >= 0:
                out[k] = float(d.efc_force[adr])
        return out

    def traffic_x(self, i: int) -> float:
        return float(self._qpos[self._traffic_qpos[i]])

    def traffic_speed(self, i: int) -> float:
        return float(self._qvel[self._traffic_qvel[i]])

    def ego_car_contact(self) -> bool:
        """True if any ego geom touches any traffic-car geom (a MuJoCo contact)."""
        d = self.data
        if d.ncon == 0:
            return False
        geoms = d.contact.geom
        ego, cars = self._ego_geoms, self._car_geoms
        for g1, g2 in geoms:
            if (g1 in ego and g2 in cars) or (g2 in ego and g1 in cars):
                return True
        return False

    def diverged(self) -> bool:
        """A MuJoCo instability warning since the last reset (NaN/inf or huge qpos, qvel, qacc;
        full contact or constraint buffers). MuJoCo resets the state when it raises the first
        three, so the caller must stop trusting the state at once."""
        return bool(self.data.warning.number[self._fault_warnings].any())

    # --- writing ----------------------------------------------------------------------------
    def set_ego_controls(self, steer: float, throttle: float, brake: float) -> None:
        """The driver's commands: front-wheel angle [rad], throttle and brake pedal [0..1]."""
        self._controls = (steer, throttle, brake)

    def set_traffic_speed(self, i: int, speed: float) -> None:
        self.data.ctrl[self._traffic_act[i]] = speed

    def step(self, nstep: int, observe: Callable[[], None] | None = None) -> None:
        """``nstep`` physics steps, the running gear updated first from the commands;
        ``observe()`` after each step when given (for traces finer than the step batch)."""
        if self.road.patches and self._near_patch_edge(nstep):
            self._step_on_patches(nstep, observe)
            return
        self.chassis.update(*self._controls)
        if self.chassis.per_step_now:
            for _ in range(nstep):
                self.chassis.step_update()
                mujoco.mj_step(self.model, self.data)
                if observe is not None:
                    observe()
            return
        if observe is None:
            mujoco.mj_step(self.model, self.data, nstep=nstep)
            return
        for _ in range(nstep):
            mujoco.mj_step(self.model, self.data)
            observe()

    def _near_patch_edge(self, nstep: int) -> bool:
        """The mu under each wheel now; whether a wheel can reach a patch's edge in ``nstep``
        steps (at the ego's speed now, with EDGE_MARGIN to spare)."""
        self.road.update(self.chassis.set_wheel_road)
        speed = abs(float(self._qvel[self._ego_qvel]))
        return self.road.edge_near(speed * nstep * float(self.model.opt.timestep) + EDGE_MARGIN)

    def _step_on_patches(self, nstep: int, observe: Callable[[], None] | None) -> None:
        """``step`` near a friction patch's edge: the mu under each wheel before every
        physics step (the first's applied by _near_patch_edge)."""
        chassis, road = self.chassis, self.road
        chassis.update(*self._controls)
        for i in range(nstep):
            if i:
                road.update(chassis.set_wheel_road)
            if chassis.per_step_now:
                chassis.step_update()
            mujoco.mj_step(self.model, self.data)
            if observe is not None:
                observe()

    def assists_acting(self) -> dict[str, bool]:
        """Which driver assists act in the current control period (chassis.py)."""
        return self.chassis.assists_acting()
