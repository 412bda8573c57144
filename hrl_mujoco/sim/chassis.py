"""The ego car's running gear, written into MuJoCo between physics steps: tyres that build
their forces up with slip, dry-friction brakes with ABS, the drive's power limit and the
steering actuator's rate limit. Part of the physics layer (hrl_mujoco/sim/physics.py calls
``update`` before every ``mj_step`` batch, so once per control period in the env).

Tyres. With the elliptic friction cone, a tyre contact's two friction rows act, inside the
cone, as a damper on the contact's slip velocity: force = -(b / R_t) v_slip, with
b = 2 / (d tc) from the pair's solreffriction time constant tc, R_t = R_n / impratio, and
R_n = (1 - d) / d * diagA the normal row's regulariser (constant: solimp fixes d = 0.5;
mjcf_scenes/builder.py TYRE_CONTACT). A tyre's linear force, C F_z alpha = C F_z v_slip / v
(C the cornering stiffness per unit load, CommonRoad's -p_ky1), is exactly such a damper, so
each period every tyre gets the coefficient c_i = C F_z,i / v, F_z,i its measured normal force:
the lateral force per axle follows the cornering stiffness times the axle load, and the cone
caps the total at mu F_z. A smaller tc adds less mass to the friction rows (MuJoCo's soft
friction adds 1/R_t = c d tc / 2 to each row, which slows the response), so tc stays near its
floor (2 dt) and c is reached through the global impratio: impratio = max_i c_i R_n,i / b_max,
then per tyre b_i = c_i R_n,i / impratio.
Sliding: MuJoCo's soft cone turns an unmet friction demand into normal force (the wheel hops).
Once c_i v_slip exceeds K_SAT mu F_z, the damping is capped at K_SAT mu F_z / v_slip and b
lowered to b_max v_sat / v_slip (v_sat = mu F_z / c), which keeps b v_slip at its value at the
onset of sliding; v_slip is the measured slip speed, raised ahead to the slip about to happen
(under ABS, S_TARGET v; with more brake torque than mu F_z R, a locked wheel: v). A tyre off the
ground gets the softest setting, so it lands softly.

Brakes. Each wheel's brake is dry friction on its spin joint (``dof_frictionloss`` = rolling
resistance + pedal T_i, T_i the wheel's share of the brake torque): it opposes the spin up to
T_i, never reverses it, and holds the car at standstill. ABS (pedal on, above ABS_SPEED): the
dry brake is released to rolling resistance and a braking-only wheel-speed servo per wheel
(ego_car.xml's abs_* actuators, implicit in every physics step) tracks the spin of S_TARGET
slip, its torque capped at pedal T_i. MuJoCo's friction has no peak, so any slip past the
tyre's saturation (mu / C, 0.05 on mu 1) gives mu F_z: the 0.2 target costs nothing in
distance, and keeps the wheels turning, so the tyres keep lateral grip.

Measured (hrl-mujoco vehicle-check; docs/DESIGN.md 6): this recipe brings the yaw-rate rise
time after a step steer to 1.02 to 1.16 of CommonRoad's single-track model at 8 to 25 m/s
(0.36 of it at 15 m/s before), stops within 1.0 to 1.12 of the friction limit on mu 1.0, 0.5
and 0.2, and costs about 20 us per control period.
"""

from __future__ import annotations

import math

import mujoco

from hrl_mujoco.mjcf_scenes import WHEELS
from hrl_mujoco.sim.assists import StabilityControl, TractionControl
from hrl_mujoco.sim.tyres import TyreSlip
from hrl_mujoco.sim.vehicle import VehicleParams

K_SAT = 2.0  # friction demand of a sliding tyre, in units of its friction cone
S_TARGET = 0.20  # ABS wheel slip target
ABS_SPEED = 2.0  # m/s; below it the dry brake holds the wheels (the car is nearly stopped)
MIN_SPEED = 1.0  # m/s, floor of the speed in c = C F_z / v (a tyre's slip angle is v_y / v)
SOFTEST = 0.01  # of b_max, the friction rows' softness for a tyre off the ground
NEAR_LIMIT = 0.5  # of the peak slip, or of a wheel's grip torque mu F_z R: past it on any
#                  wheel, the tyres' friction and traction control update every physics step
ABS_PEAK_SHARE = 0.8  # tyre_model 'peak': ABS holds this share of the tyre's peak slip ratio
#                       (when below S_TARGET), so the wheels stay on the rising side of the curve


class Chassis:
    """Brakes, ABS, tyre damping, drive and steering limits of the ego car in one scene."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, vehicle: VehicleParams,
                 dt_between_updates: float):
        m = self.model = model
        self.data, self.vehicle = data, vehicle
        self.dt = dt_between_updates  # s, for the measured deceleration and the steering rate
        pairs = [int(m.pair(f"tyre_{w}").id) for w in WHEELS]
        self._pairs = pairs
        self._tyre_slot = {int(m.pair_geom2[p]): k for k, p in enumerate(pairs)}
        self._spin = [int(m.joint(f"ego/{w}_spin").dofadr[0]) for w in WHEELS]
        self._abs = [int(m.actuator(f"ego/abs_{w}").id) for w in WHEELS]
        self._steer = int(m.actuator("ego/steer").id)
        self._throttle = int(m.actuator("ego/throttle").id)
        root = m.joint("ego/ego_root/")
        self._vadr = int(root.dofadr[0])
        self._chassis = int(m.body("ego/chassis").id)
        self._wheel_y = [float(m.body(f"ego/{w}_knuckle").pos[1]) for w in WHEELS]
        self.wheel_radius = float(m.geom_size[m.geom("ego/rear_left_tyre").id, 0])
        self.rolling_resistance = float(m.dof_frictionloss[self._spin[0]])
        front = 0.5 * vehicle.brake_torque * vehicle.brake_front_share
        rear = 0.5 * vehicle.brake_torque * (1.0 - vehicle.brake_front_share)
        self.brake_max = [front, front, rear, rear]  # N m per wheel at full pedal
        d = float(m.pair_solimp[pairs[0], 1])  # the impedance, constant (solimp dmin = dmax)
        self._impedance = d
        self._b_max = 2.0 / (d * float(m.pair_solreffriction[pairs[0], 0]))
        self._steer_max = float(m.actuator_ctrlrange[self._steer, 1])
        # The model values this module rewrites, as compiled: every episode starts from them,
        # so an episode does not depend on the one before it.
        self._compiled = (float(m.opt.impratio), m.pair_solreffriction[pairs, 0].copy(),
                          m.actuator_forcerange[self._abs, 0].copy())
        self._normal_regulariser: list[float | None] = [None] * 4  # R_n per tyre, measured
        self._abs_slip = [S_TARGET] * 4  # per wheel
        # The per-step running gear (tyres.py, assists.py): only for the vehicles that ask.
        self.tyres: TyreSlip | None = None
        self.traction: TractionControl | None = None
        self.stability: StabilityControl | None = None
        self.per_step = vehicle.tyre_model == "peak" or vehicle.traction_control
        self.per_step_now = False  # this control period: update before every physics step
        front_share = vehicle.drive_front_share
        self._drive_max = [0.5 * vehicle.drive_torque * (front_share if k < 2 else 1.0 - front_share)
                           for k in range(4)]  # N m per wheel at full throttle
        if self.per_step or vehicle.stability_control:
            self.tyres = TyreSlip(m, data, vehicle.name, vehicle.tyre_model == "peak")
        if vehicle.traction_control:
            self.traction = TractionControl(vehicle.traction_slip_target,
                                            vehicle.drive_front_share,
                                            float(m.opt.timestep))
        if vehicle.stability_control:
            track = abs(self._wheel_y[0] - self._wheel_y[1])
            self.stability = StabilityControl(vehicle.mass, vehicle.a, vehicle.b, track,
                                              self.wheel_radius, self.brake_max, self.dt)
            self._steer_qpos = [int(m.joint(f"ego/{w}_steer").qposadr[0]) for w in WHEELS[:2]]
        self._throttle_command = 0.0
        self._abs_on = False
        self._fz = [0.0] * 4
        # Views of the model and data arrays written every period (fixed-size arrays: their
        # memory stays put for the model's life), and the model values as last written.
        self._opt = m.opt
        self._ctrl = data.ctrl
        self._frictionloss = m.dof_frictionloss
        self._timeconst = m.pair_solreffriction
        self._pair_mu = m.pair_friction
        self._qvel_view = data.qvel
        self._xmat = data.xmat
        self._pairs_first = pairs[0] if pairs == list(range(pairs[0], pairs[0] + 4)) else -1
        self._written_friction: list[float] | None = None
        self.reset()

    def reset(self) -> None:
        """At the start of an episode (before its first forward pass): the tyre, brake and ABS
        settings as compiled, no brake history, the steering centred."""
        m = self.model
        impratio, timeconst, caps = self._compiled
        m.opt.impratio = impratio
        m.pair_solreffriction[self._pairs, 0] = timeconst
        m.actuator_forcerange[self._abs, 0] = caps
        for k in range(4):
            m.dof_frictionloss[self._spin[k]] = self.rolling_resistance
        self._written_friction = [self.rolling_resistance] * 4
        self._last_speed: float | None = None
        self._steer_applied = 0.0
        self._abs_active = True  # the first update writes the ABS caps
        self._fz = [0.0] * 4
        self.per_step_now = False
        if self.tyres is not None:
            self.tyres.reset()
        if self.traction is not None:
            self.traction.reset()
        if self.stability is not None:
            self.stability.reset()

    def set_road(self, mu: float) -> None:
        """The road's friction under the tyres (the tyre model's curve and ABS's slip)."""
        if self.tyres is None:
            return
        self.tyres.set_road(mu)
        if self.tyres.peak:
            self._abs_slip = [min(S_TARGET,
                                  ABS_PEAK_SHARE * self.tyres.curve.longitudinal.peak_slip)] * 4

    def set_wheel_road(self, k: int, mu: float) -> None:
        """The road's friction under wheel ``k`` alone (road_friction.py): its contact pair,
        its tyre curve and its ABS slip."""
        self.model.pair_friction[self._pairs[k], :2] = mu
        if self.tyres is None:
            return
        self.tyres.set_wheel_road(k, mu)
        if self.tyres.peak:
            self._abs_slip[k] = min(S_TARGET, ABS_PEAK_SHARE
                                    * self.tyres.curves[k].longitudinal.peak_slip)

    def _plan_steps(self, brake: float) -> None:
        """The tyres' slips now; per-step updates for this control period if any wheel is
        past NEAR_LIMIT of its peak slip or its drive or brake torque past NEAR_LIMIT of its
        grip torque (the last period's normal force); else traction control once now."""
        tyres = self.tyres
        tyres.update()
        curve = tyres.curve
        kp, ap = curve.longitudinal.peak_slip, curve.lateral.peak_slip
        near = NEAR_LIMIT * NEAR_LIMIT
        grip = NEAR_LIMIT * tyres.road_mu * self.wheel_radius
        throttle = self._throttle_command
        now = False
        for k in range(4):
            ux, uy = tyres.kappa[k] / kp, tyres.alpha[k] / ap
            torque = max(brake * self.brake_max[k], throttle * self._drive_max[k])
            if ux * ux + uy * uy > near or torque > grip * self._fz[k]:
                now = True
                break
        self.per_step_now = now
        if self.traction is not None and not now:
            limit = self.traction.update(tyres.kappa, self.dt)
            self.data.ctrl[self._throttle] = min(throttle, limit)

    def step_update(self) -> None:
        """Before each physics step (``per_step`` vehicles): the tyres' slips and friction, and
        traction control's throttle."""
        self.tyres.update()
        if self.traction is not None:
            limit = self.traction.update(self.tyres.kappa)
            self.data.ctrl[self._throttle] = min(self._throttle_command, limit)

    def assists_acting(self) -> dict[str, bool]:
        """Which assists act now: ABS (braking above its speed), traction control (its limit
        below the driver's throttle), stability control (a wheel braked)."""
        return {"abs": self._abs_on,
                "traction_control": self.traction is not None
                and self.traction.limit < self._throttle_command,
                "stability_control": self.stability is not None and self.stability.active}

    def forget_contacts(self) -> None:
        """The tyres' contact scales change with the car's masses: measure them again."""
        self._normal_regulariser = [None] * 4

    def update(self, steer: float, throttle: float, brake: float) -> None:
        """Writes the actuator commands and the tyre, brake and ABS settings for the steps that
        follow. ``steer`` [rad], ``throttle`` and ``brake`` [0..1] as the driver commands them."""
        d, v = self.data, self.vehicle
        # Plain Python floats throughout: numpy scalar arithmetic would triple the cost.
        q = self._qvel_view[self._vadr:self._vadr + 6].tolist()
        xm = self._xmat[self._chassis].tolist()
        speed = xm[0] * q[0] + xm[3] * q[1]  # forward speed of the chassis origin
        yaw_rate = xm[6] * q[3] + xm[7] * q[4] + xm[8] * q[5]
        brake = min(max(brake, 0.0), 1.0)
        throttle = min(max(throttle, 0.0), 1.0)
        abs_on = v.abs and brake > 0.0 and speed > ABS_SPEED
        self._abs_on = abs_on
        self._write_controls(steer, throttle, speed)
        if self.per_step:
            self._plan_steps(brake)
        self._schedule_tyres(speed, brake, abs_on)
        if self.stability is not None:
            lateral = xm[1] * q[0] + xm[4] * q[1]
            wheels = 0.5 * float(d.qpos[self._steer_qpos[0]] + d.qpos[self._steer_qpos[1]])
            self.stability.update(speed, lateral, yaw_rate, wheels, self.tyres.road_mu, self._fz)
            if self.stability.throttle_scale < 1.0:
                self._throttle_command *= self.stability.throttle_scale
                self.data.ctrl[self._throttle] = self._throttle_command
        self._write_brakes(speed, yaw_rate, brake, abs_on)

    # --- the driver's commands through the actuator limits ---------------------------------
    def _write_controls(self, steer: float, throttle: float, speed: float) -> None:
        v, ctrl = self.vehicle, self._ctrl
        steer = max(-self._steer_max, min(self._steer_max, steer))
        step = v.steer_rate_max * self.dt
        if abs(steer - self._steer_applied) > step:
            steer = self._steer_applied + math.copysign(step, steer - self._steer_applied)
        self._steer_applied = steer
        ctrl[self._steer] = steer
        # Above power_speed the engine's power caps the torque: at most T_max v_switch / v
        # (CommonRoad's acceleration constraint).
        if speed > v.power_speed:
            throttle = min(throttle, v.power_speed / speed)
        ctrl[self._throttle] = throttle
        self._throttle_command = throttle

    # --- tyres --------------------------------------------------------------------------------
    def _schedule_tyres(self, speed: float, brake: float, abs_on: bool) -> None:
        d = self.data
        c_norm, b_max = self.vehicle.cornering_stiffness, self._b_max
        v = max(abs(speed), MIN_SPEED)
        c_times_r = [0.0] * 4  # c_i R_n,i
        b_wanted = [b_max] * 4
        n = min(d.ncon, 8)  # the tyre pairs' contacts come first
        if n:
            contact = d.contact  # one struct view: each access builds a new one
            geom2 = contact.geom[:n, 1].tolist()
            address = contact.efc_address[:n].tolist()
            force, velocity = d.efc_force.tolist(), d.efc_vel.tolist()
            mu = self._pair_mu[:, 0].tolist()
            for i in range(n):
                k = self._tyre_slot.get(geom2[i], -1)
                adr = address[i]
                if k < 0 or adr < 0:
                    continue
                if self._normal_regulariser[k] is None:
                    d_imp = self._impedance
                    self._normal_regulariser[k] = (1.0 - d_imp) / d_imp * float(
                        d.efc_diagA[adr])
                fz = force[adr]
                self._fz[k] = fz
                if fz <= 0.0:
                    continue
                c = c_norm * fz / v
                b = b_max
                mu_fz = mu[self._pairs[k]] * fz
                slip = math.hypot(velocity[adr + 1], velocity[adr + 2])
                if abs_on:
                    slip = max(slip, self._abs_slip[k] * v)
                elif brake * self.brake_max[k] > mu_fz * self.wheel_radius:
                    slip = max(slip, v)  # a wheel about to lock slides at the car's speed
                slip = max(slip, 1e-6)
                c_sliding = K_SAT * mu_fz / slip
                if c_sliding < c:
                    b = b_max * (mu_fz / c) / slip
                    c = c_sliding
                c_times_r[k] = c * self._normal_regulariser[k]
                b_wanted[k] = b
        impratio = max([c / b for c, b in zip(c_times_r, b_wanted)])
        if impratio <= 0.0:
            return  # no tyre on the ground: leave the settings as they are
        self._opt.impratio = impratio
        two_over_d, b_min = 2.0 / self._impedance, SOFTEST * b_max
        values = [two_over_d / max(c_times_r[k] / impratio if c_times_r[k] > 0.0 else b_min,
                                   b_min) for k in range(4)]
        first = self._pairs_first
        if first >= 0:
            self._timeconst[first:first + 4, 0] = values
        else:
            for k in range(4):
                self._timeconst[self._pairs[k], 0] = values[k]

    # --- brakes and ABS -----------------------------------------------------------------------
    def _write_brakes(self, speed: float, yaw_rate: float, brake: float, abs_on: bool) -> None:
        m, ctrl = self.model, self._ctrl
        decel = 0.0 if self._last_speed is None else max((self._last_speed - speed) / self.dt,
                                                         0.0)
        self._last_speed = speed
        friction, caps = self._frictionloss, m.actuator_forcerange
        if abs_on:
            # Each wheel centre's forward speed half a period ahead (the yaw moves the wheels
            # of one side faster than the other), at S_TARGET slip.
            ahead = max(speed - 0.5 * decel * self.dt, 0.0)
            for k in range(4):
                gain = (1.0 - self._abs_slip[k]) / self.wheel_radius
                friction[self._spin[k]] = self.rolling_resistance
                ctrl[self._abs[k]] = gain * max(ahead - yaw_rate * self._wheel_y[k], 0.0)
                caps[self._abs[k], 0] = -brake * self.brake_max[k]
            self._written_friction = [self.rolling_resistance] * 4
            self._abs_active = True
            return
        rolling = self.rolling_resistance
        wanted = [rolling + brake * self.brake_max[k] for k in range(4)]
        if self.stability is not None and self.stability.active:
            torques = self.stability.torques
            wanted = [wanted[k] + torques[k] for k in range(4)]
        if wanted != self._written_friction:  # unchanged values are not written again
            for k in range(4):
                friction[self._spin[k]] = wanted[k]
            self._written_friction = wanted
        if self._abs_active:
            for k in range(4):
                caps[self._abs[k], 0] = 0.0
                ctrl[self._abs[k]] = 0.0
            self._abs_active = False
