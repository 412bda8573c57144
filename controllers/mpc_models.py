"""The identified plants the MPC is built from (controllers/mpc.py): the speed loop and the
steering as the gains file's provenance holds them (written by ``hrl-mujoco tune-pid``), and
``IdentifiedCar``, the same plants as a small simulator for checking the tracker offline.
Pure numerical code."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SpeedModel:
    """The identified speed loop (FOPDT, controllers/identification.py) as the gains file's
    ``provenance.speed_model_median`` holds it, with the brake's own gain:

        v'(t) = (K (throttle(t - theta) - u0) - (v(t) - y0)) / tau - brake_gain brake(t)

    K in (m/s) per unit pedal, tau in s, u0 the pedal that held the speed y0 [m/s] in the
    experiments; the pedal is in [-1, 1], positive throttle, negative brake. Assumed here:

    - the pedal acts at once (the identified dead time is 5 ms, a tenth of a period);
    - above zero pedal the identified model holds: about 3.1 m/s^2 per unit throttle, less
      the drag term (v - y0) / tau;
    - below it the brake acts at ``brake_gain`` [m/s^2 per unit brake], the vehicle's brake
      torque over wheel radius and mass (13 m/s^2 for today's car), not the identified K:
      tune-pid's brake steps (-0.1 from the hold pedal of about 0.08) mostly release the
      throttle and reach only 0.02 of brake, so the fit does not see the brake's gain; with
      the fitted gain on the brake the car braked 2.5 times harder than planned (measured:
      10 m/s^3 jerk spikes where the plan had 2.6).

    The MPC plans accelerations and turns them into a pedal with ``pedal``."""

    K: float  # (m/s) per unit pedal
    tau: float  # s
    u0: float  # pedal
    y0: float  # m/s
    brake_gain: float  # m/s^2 per unit brake pedal

    def pedal(self, accel: float, speed: float) -> float:
        """The pedal whose model acceleration at ``speed`` [m/s] is ``accel`` [m/s^2]."""
        throttle = self.u0 + (self.tau * accel + speed - self.y0) / self.K
        if throttle >= 0.0:
            return throttle
        return (accel - self.accel(0.0, speed)) / self.brake_gain  # below coasting: brake

    def accel(self, pedal: float, speed: float) -> float:
        """The model acceleration [m/s^2] of a pedal at ``speed`` [m/s]."""
        coast = (self.K * (max(pedal, 0.0) - self.u0) - (speed - self.y0)) / self.tau
        return coast + self.brake_gain * min(pedal, 0.0)


@dataclass(frozen=True)
class SteeringModel:
    """The identified steering (``provenance.steering_model_median``): a lag tau [s] after a
    dead time theta [s], then a kinematic bicycle of wheelbase L [m]. ``cg_to_rear`` [m] is
    the vehicle's own (not identified): where the CG sits sets its side-slip."""

    L: float
    tau: float
    theta: float
    cg_to_rear: float


def models_from_provenance(provenance: Mapping[str, Any], cg_to_rear: float,
                           brake_gain: float) -> tuple[SpeedModel, SteeringModel]:
    """The two identified plants from a gains file's provenance (ValueError if absent), with
    the vehicle's CG to rear axle [m] and brake gain [m/s^2 per unit brake]."""
    try:
        s, d = provenance["speed_model_median"], provenance["steering_model_median"]
        speed = SpeedModel(float(s["K"]), float(s["tau"]), float(s["u0"]), float(s["y0"]),
                           float(brake_gain))
        steering = SteeringModel(float(d["L"]), float(d["tau"]), float(d["theta"]),
                                 float(cg_to_rear))
    except (KeyError, TypeError, ValueError):
        raise ValueError("the gains file's provenance has no identified speed_model_median (K, "
                         "tau, u0, y0) and steering_model_median (L, tau, theta), which the "
                         "MPC is built from: use a gains file that hrl-mujoco tune-pid "
                         "wrote") from None
    if not (speed.K > 0 and speed.tau > 0 and speed.brake_gain > 0 and steering.L > 0
            and steering.tau >= 0 and steering.theta >= 0 and steering.tau + steering.theta > 0):
        raise ValueError(f"identified models out of range for the MPC: {speed}, {steering}")
    return speed, steering


@dataclass
class IdentifiedCar:
    """The identified plants as a small simulator (the MPC's own model without its
    linearisation: steering lag, kinematic bicycle at the CG, speed model), integrated in
    ``substeps`` per period: the tracker checked offline, without MuJoCo (tests, benchmarks)."""

    speed_model: SpeedModel
    steering: SteeringModel
    x: float = 0.0  # m
    y: float = 0.0  # m
    yaw: float = 0.0  # rad
    speed: float = 0.0  # m/s
    delta: float = 0.0  # rad, front-wheel angle after the lag

    def step(self, steer: float, throttle: float, brake: float, dt: float,
             substeps: int = 10) -> None:
        st = self.steering
        accel = self.speed_model.accel(throttle - brake, self.speed)
        h = dt / substeps
        decay = 1.0 - math.exp(-h / (st.tau + st.theta))
        for _ in range(substeps):
            self.delta += (steer - self.delta) * decay
            slip = math.atan(st.cg_to_rear / st.L * math.tan(self.delta))
            self.x += self.speed * math.cos(self.yaw + slip) * h
            self.y += self.speed * math.sin(self.yaw + slip) * h
            self.yaw += self.speed * math.cos(slip) * math.tan(self.delta) / st.L * h
            self.speed = max(self.speed + accel * h, 0.0)
