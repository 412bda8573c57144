"""``hrl-mujoco vehicle-check``: standard manoeuvres on our car and on CommonRoad's models with
the same parameters, figures side by side, judged against the goals below.

Our car runs on an empty road through the public physics handle (ScenePhysics): commands once
per 50 ms control period as in the env, the state logged after every 5 ms physics step, speeds
at the centre of mass. The references (hrl_mujoco/sim/reference_models.py) get the geometry
measured on the compiled model, and the front-wheel angle our car's wheels actually followed
(so the steering servo's lag is not counted as a model difference).

Manoeuvres: step steer (ISO 7401 style) at 8, 15 and 25 m/s with the same lateral acceleration
(0.04 rad at 15 m/s); sine steer at 0.5 and 1 Hz; steady-state circle (ISO 4138 style, 15 m/s,
steer ramp 0.01 rad/s); straight-line full braking on mu 1.0, 0.5 and 0.2 from 15 and 25 m/s,
with ABS and without (wheel lock against MB's); full throttle from standstill to 50 km/h (timed
from 1 m/s for the comparison); at the limit (limit_handling.py): braking in a turn, power on in
a turn, a step from mu 1.0 to 0.2 in the middle of a lane change.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.base.files import save_figure, write_json
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.envs.config import ControlConfig, VehicleConfig
from hrl_mujoco.eval import vehicle_plots, vehicle_report
from hrl_mujoco.sim.physics import ScenePhysics
from hrl_mujoco.sim.reference_models import (
    CarGeometry,
    multi_body_full_brake,
    multi_body_full_throttle,
    simulate_single_track,
)
from hrl_mujoco.sim.vehicle import VehicleParams, load_vehicle
from hrl_mujoco.studies.friction_step import friction_step
from hrl_mujoco.studies.limit_handling import braking_in_turn, limit_panels, power_on_in_turn

CONTROL_PERIOD = ControlConfig.control_period  # s, the env's
SUBSTEPS = round(CONTROL_PERIOD / VehicleConfig.physics_dt)  # physics steps per control period
STEER_ON = 1.0  # s of straight driving at speed before a steering input
STEP_SPEEDS = (8.0, 15.0, 25.0)  # m/s
STEP_AT_15 = 0.04  # rad at 15 m/s; scaled by (15 / v)^2 for the same lateral acceleration
SINE_FREQUENCIES = (0.5, 1.0)  # Hz
BRAKE_MUS = (1.0, 0.5, 0.2)
BRAKE_SPEEDS = (15.0, 25.0)  # m/s
BRAKE_ON = 0.5  # s of driving before the pedal
CIRCLE_SPEED, CIRCLE_RATE, CIRCLE_TIME = 15.0, 0.01, 25.0  # m/s, rad/s, s
TARGET_SPEED_50 = 50.0 / 3.6  # m/s
ACCEL_FROM = 1.0  # m/s: the acceleration is timed from here (MB cannot start from standstill)
PART_GRIP = 0.7  # of the driven axle's static grip torque: the part-throttle run

# The goals. Lateral dynamic figures within 25% of the reference (an absolute floor
# where the reference is near zero: ST is neutral-steer and does not overshoot here).
STEADY_TOLERANCE = 0.05
DYNAMIC_TOLERANCE = 0.25
OVERSHOOT_FLOOR = 0.02  # of the steady value
UNDERSTEER_FLOOR = 0.25  # deg/g
BRAKING_DISTANCE = (1.0, 1.2)  # of the friction limit, mu 1.0 and 0.5
MFDD_RANGE = (0.8, 1.02)  # mu g
PEAK_DECEL_MAX = 1.2  # mu g
SLOWEST_SPIN = -0.5  # rad/s
PEAK_LATERAL = (0.85, 1.05)  # g on mu 1
LOCKED = 0.3  # of the braking time: a wheel locked for longer counts as locking


class ScriptedDrive:
    """Our car on an empty road (traffic parked far away), driven by scripted commands."""

    def __init__(self, vehicle: VehicleParams, mu: float = 1.0):
        self.vehicle = vehicle
        self.physics = ScenePhysics(3.5, 3000.0, -50.0, 0.005, vehicle, CONTROL_PERIOD)
        self.physics.set_conditions(mu, 1.0)
        m = self.physics.model
        self._root = int(m.body("ego/").id)
        self.mass = float(m.body_subtreemass[self._root])

    def geometry(self) -> CarGeometry:
        """Mass, axle distances, yaw inertia and CoG height as the compiled model has them."""
        return self.physics.car_geometry()

    def run(self, v0: float, seconds: float, steer: Callable[[float], float],
            brake: Callable[[float], float] = lambda t: 0.0, hold_speed: float | None = None,
            throttle: Callable[[float], float] | None = None) -> dict[str, np.ndarray]:
        """Drives for ``seconds`` from ``v0``: ``steer(t)``, ``brake(t)`` per control period;
        the throttle holds ``hold_speed`` (a PI on the CoM speed, as acceleration) unless
        ``throttle(t)`` is given. Returns the trace at every physics step."""
        phys, v = self.physics, self.vehicle
        phys.reset(v0, [2900.0, -40.0, -45.0], [0.0, 0.0, 0.0])
        d = phys.data
        torque_per_accel = self.mass * phys.wheel_radius / v.drive_torque  # throttle per m/s^2
        rolling = 4.0 * phys.chassis.rolling_resistance / v.drive_torque
        log: dict[str, list] = {k: [] for k in ("t", "x", "y", "yaw", "speed", "lateral_speed",
                                                 "yaw_rate", "steer", "spins", "normal")}

        def observe() -> None:
            ego = phys.ego()  # speeds at the centre of mass
            log["t"].append(phys.time)
            com = d.subtree_com[self._root]
            log["x"].append(float(com[0]))
            log["y"].append(float(com[1]))
            log["yaw"].append(ego.yaw)
            log["speed"].append(ego.speed)
            log["lateral_speed"].append(ego.lateral_speed)
            log["yaw_rate"].append(ego.yaw_rate)
            log["steer"].append(phys.steer_angle())
            log["spins"].append(phys.wheel_spins())
            log["normal"].append(phys.tyre_normal_forces())

        observe()
        integral = 0.0
        for k in range(int(seconds / CONTROL_PERIOD + 0.5)):
            t = k * CONTROL_PERIOD
            b = brake(t)
            if throttle is not None:
                thr = throttle(t)
            elif hold_speed is not None and b <= 0.0:
                error = hold_speed - phys.ego().speed
                integral = min(max(integral + error * CONTROL_PERIOD, -2.0), 2.0)
                thr = min(max(rolling + torque_per_accel * (2.0 * error + 1.0 * integral),
                              0.0), 1.0)
            else:
                thr = 0.0
            phys.set_ego_controls(steer(t), thr, b)
            phys.step(SUBSTEPS, observe=observe)
        out = {k: np.asarray(val, dtype=float) for k, val in log.items()}
        out["t"] -= out["t"][0]
        out["yaw"] = np.unwrap(out["yaw"])
        return out


def _ratio(ours: float, reference: float) -> float:
    return ours / reference if reference else math.nan


def _within(ours: float, reference: float, tolerance: float, floor: float = 0.0) -> bool:
    return abs(ours - reference) <= max(tolerance * abs(reference), floor)


def step_steer(drive: ScriptedDrive, car: CarGeometry, speed: float) -> dict[str, Any]:
    angle = STEP_AT_15 * (15.0 / speed) ** 2
    trace = drive.run(speed, STEER_ON + 3.0, lambda t: angle if t >= STEER_ON - 1e-9 else 0.0,
                      hold_speed=speed)
    ours = vehicle_report.step_figures(trace["t"], trace["yaw_rate"], STEER_ON)
    v_mean = float(np.mean(trace["speed"][trace["t"] >= STEER_ON]))
    ref = simulate_single_track(car, trace["t"], trace["steer"], v_mean)
    theirs = vehicle_report.step_figures(ref["t"], ref["yaw_rate"], STEER_ON)
    return {"speed_m_s": speed, "steer_rad": angle, "mujoco": ours, "single_track": theirs,
            "steady_ratio": _ratio(ours["steady"], theirs["steady"]),
            "t90_ratio": _ratio(ours["t90_s"], theirs["t90_s"]),
            "checks": {
                "steady_gain_within_5pct": _within(ours["steady"], theirs["steady"],
                                                   STEADY_TOLERANCE),
                "t90_within_25pct": _within(ours["t90_s"], theirs["t90_s"], DYNAMIC_TOLERANCE),
                "overshoot_within_25pct": _within(ours["overshoot"], theirs["overshoot"],
                                                  DYNAMIC_TOLERANCE, OVERSHOOT_FLOOR)},
            "_traces": (trace, ref)}


def sine_steer(drive: ScriptedDrive, car: CarGeometry, speed: float,
               frequency: float) -> dict[str, Any]:
    amplitude = 0.5 * STEP_AT_15 * (15.0 / speed) ** 2
    seconds = STEER_ON + 4.0 / frequency
    trace = drive.run(speed, seconds, lambda t: amplitude * math.sin(
        2.0 * math.pi * frequency * (t - STEER_ON)) if t >= STEER_ON else 0.0, hold_speed=speed)
    window = (seconds - 2.0 / frequency, seconds)  # the last two periods
    ours = vehicle_report.sine_figures(trace["t"], trace["steer"], trace["yaw_rate"], frequency, window)
    v_mean = float(np.mean(trace["speed"][trace["t"] >= STEER_ON]))
    ref = simulate_single_track(car, trace["t"], trace["steer"], v_mean)
    theirs = vehicle_report.sine_figures(ref["t"], ref["steer"], ref["yaw_rate"], frequency, window)
    return {"speed_m_s": speed, "frequency_hz": frequency, "mujoco": ours,
            "single_track": theirs,
            "checks": {"gain_within_25pct": _within(ours["gain"], theirs["gain"],
                                                    DYNAMIC_TOLERANCE),
                       "phase_within_25pct": _within(ours["phase_deg"], theirs["phase_deg"],
                                                     DYNAMIC_TOLERANCE)},
            "_traces": (trace, ref)}


def circle(vehicle: VehicleParams, car: CarGeometry) -> dict[str, Any]:
    drive = ScriptedDrive(vehicle, mu=1.0)
    trace = drive.run(CIRCLE_SPEED, STEER_ON + CIRCLE_TIME,
                      lambda t: CIRCLE_RATE * max(t - STEER_ON, 0.0), hold_speed=CIRCLE_SPEED)
    ours = vehicle_report.circle_figures(trace["t"], trace["steer"], trace["speed"],
                             trace["lateral_speed"], trace["yaw_rate"], car.a + car.b, STEER_ON)
    linear = trace["t"] <= STEER_ON + 12.0  # the reference is linear: its first 12 s suffice
    ref = simulate_single_track(car, trace["t"][linear], trace["steer"][linear], CIRCLE_SPEED)
    lateral = np.zeros_like(ref["t"])
    ref_lateral_speed = ref["speed"] * np.sin(ref["slip_angle"])
    theirs = vehicle_report.circle_figures(ref["t"], ref["steer"], ref["speed"] * np.cos(ref["slip_angle"]),
                               ref_lateral_speed + lateral, ref["yaw_rate"], car.a + car.b,
                               STEER_ON)
    return {"mujoco": ours, "single_track": {
                "understeer_gradient_deg_per_g": theirs["understeer_gradient_deg_per_g"]},
            "checks": {
                "understeer_gradient_within_25pct": _within(
                    ours["understeer_gradient_deg_per_g"],
                    theirs["understeer_gradient_deg_per_g"], DYNAMIC_TOLERANCE,
                    UNDERSTEER_FLOOR),
                "peak_lateral_accel_0.85_to_1.05_g": PEAK_LATERAL[0]
                <= ours["peak_lateral_accel_g"] <= PEAK_LATERAL[1]},
            "_traces": (trace, ref)}


def braking(vehicle: VehicleParams, car: CarGeometry, mu: float, v0: float,
            reference: bool) -> dict[str, Any]:
    out: dict[str, Any] = {"mu": mu, "v0_m_s": v0}
    traces = {}
    for name, with_abs in (("abs", True), ("no_abs", False)):
        drive = ScriptedDrive(dataclasses.replace(vehicle, abs=with_abs), mu)
        seconds = BRAKE_ON + 1.3 * v0 / (mu * vehicle_report.G) + 1.0
        trace = drive.run(v0, seconds, lambda t: 0.0,
                          brake=lambda t: 1.0 if t >= BRAKE_ON - 1e-9 else 0.0, hold_speed=v0)
        out[name] = vehicle_report.braking_figures(trace["t"], trace["x"], trace["speed"], trace["spins"],
                                       BRAKE_ON, drive.physics.wheel_radius, mu)
        moving = trace["speed"] > 1.0
        out[name]["hop_fraction"] = float(
            ((trace["normal"] < 1.0).any(axis=1) & moving).sum() / max(moving.sum(), 1))
        traces[name] = trace
    f = out["abs"]
    checks = {"slowest_spin_at_least_-0.5": f["slowest_spin_rad_s"] >= SLOWEST_SPIN,
              "mfdd_0.8_to_1.02_mu_g": MFDD_RANGE[0] <= f["mfdd_mu_g"] <= MFDD_RANGE[1],
              "peak_decel_at_most_1.2_mu_g": f["peak_decel_mu_g"] <= PEAK_DECEL_MAX}
    if mu >= 0.5:
        checks["distance_1.0_to_1.2_of_limit"] = (BRAKING_DISTANCE[0] - 0.005
                                                  <= f["distance_over_limit"]
                                                  <= BRAKING_DISTANCE[1])
    if reference:
        mb = multi_body_full_brake(car, v0, mu)
        moving = mb["speed"] > 1.0
        mb_locked = ((mb["spins"] < 0.05 * mb["speed"][:, None] / car.wheel_radius)
                     & moving[:, None]).sum(axis=0) / max(moving.sum(), 1)
        stop = mb["stopping_distance_m"]
        out["multi_body_no_abs"] = {
            "stopping_distance_m": stop,
            "distance_over_limit": None if stop is None else stop / (v0 ** 2 / (2 * mu * vehicle_report.G)),
            "locked_fraction": [float(x) for x in mb_locked],
            "yaw_at_end_rad": float(mb["yaw"][-1]),
            "diverged_at_s": mb["diverged_at_s"]}
        # Wheel lock per axle (a wheel locked for more than LOCKED of the braking time), judged
        # where MB stays valid: it fails (NaN) when its car spins on locked rear wheels.
        if mb["diverged_at_s"] is None:
            ours = out["no_abs"]["locked_fraction"]
            ours_axles = [max(ours[0], ours[1]) > LOCKED, max(ours[2], ours[3]) > LOCKED]
            theirs_axles = [max(mb_locked[0], mb_locked[1]) > LOCKED,
                            max(mb_locked[2], mb_locked[3]) > LOCKED]
            checks["without_abs_the_axles_lock_where_mb_s_do"] = ours_axles == theirs_axles
        traces["multi_body"] = mb
        if stop is not None:
            checks["without_abs_distance_within_25pct_of_mb"] = _within(
                out["no_abs"]["stopping_distance_m"], stop, DYNAMIC_TOLERANCE)
    checks["abs_shorter_than_without"] = (f["stopping_distance_m"]
                                          < out["no_abs"]["stopping_distance_m"])
    out["checks"] = checks
    out["_traces"] = traces
    return out


def acceleration(vehicle: VehicleParams, car: CarGeometry, reference: bool) -> dict[str, Any]:
    """Full throttle, and a part throttle that stays below the driven wheels' grip (a
    rear-driven preset's full torque spins its wheels, and MB's spinning car leaves its valid
    range), from standstill; timed from 1 m/s to 50 km/h against MB from 1 m/s."""
    out: dict[str, Any] = {"_traces": {}}
    # The driven axle's static grip torque on mu 1; a part throttle at PART_GRIP of it.
    front = car.b / (car.a + car.b)
    share = vehicle.drive_front_share * front + (1.0 - vehicle.drive_front_share) * (1.0 - front)
    grip = share * car.mass * vehicle_report.G * car.wheel_radius
    throttles = [1.0] + ([PART_GRIP * grip / vehicle.drive_torque]
                         if vehicle.drive_torque > grip else [])
    for throttle in throttles:
        drive = ScriptedDrive(vehicle, mu=1.0)
        trace = drive.run(0.0, 15.0, lambda t: 0.0, throttle=lambda t, u=throttle: u)
        ours = vehicle_report.time_to_speed(trace["t"], trace["speed"], ACCEL_FROM, TARGET_SPEED_50)
        row: dict[str, Any] = {"throttle": throttle, "mujoco_seconds_1_m_s_to_50_kmh": ours,
                               "mujoco_seconds_0_to_50_kmh": vehicle_report.time_to_speed(
                                   trace["t"], trace["speed"], 0.0, TARGET_SPEED_50)}
        out["_traces"][f"mujoco_{throttle:.2f}"] = trace
        if reference:
            part = dataclasses.replace(car, drive_torque=throttle * car.drive_torque)
            mb = multi_body_full_throttle(part, ACCEL_FROM, t_end=15.0)
            theirs = vehicle_report.time_to_speed(mb["t"], mb["speed"], ACCEL_FROM, TARGET_SPEED_50)
            row["multi_body_seconds_1_m_s_to_50_kmh"] = theirs
            row["multi_body_diverged_at_s"] = mb["diverged_at_s"]
            if mb["diverged_at_s"] is None:
                row["checks"] = {"within_25pct": _within(ours, theirs, DYNAMIC_TOLERANCE)}
            out["_traces"][f"multi_body_{throttle:.2f}"] = mb
        out[f"throttle_{throttle:.2f}"] = row
    return out


def _strip(value: Any) -> Any:
    """The report without the traces (kept only for the plots)."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if not k.startswith("_")}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _all_checks(report: Any) -> dict[str, bool]:
    found: dict[str, bool] = {}

    def walk(node: Any, where: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                if k == "checks":
                    found.update({f"{where}{name}": bool(ok) for name, ok in v.items()})
                elif not k.startswith("_"):
                    walk(v, f"{where}{k}/")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{where}{i}/")

    walk(report, "")
    return found


def run_vehicle_check(vehicle_spec: str, out: str | Path | None, quick: bool = False,
                      progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """All manoeuvres (``quick``: the step steers at 15 m/s and the brakes from 15 m/s on
    mu 1.0, without the multi-body reference); writes report.json and the plots to ``out``."""
    vehicle = load_vehicle(vehicle_spec)
    say = progress or (lambda text: None)
    drive = ScriptedDrive(vehicle)
    car = drive.geometry()
    report: dict[str, Any] = {"vehicle": dataclasses.asdict(vehicle),
                              "geometry_given_to_references": dataclasses.asdict(car)}
    speeds = (15.0,) if quick else STEP_SPEEDS
    say("step steer")
    report["step_steer"] = [step_steer(drive, car, v) for v in speeds]
    if not quick:
        say("sine steer")
        report["sine_steer"] = [sine_steer(drive, car, v, f) for v in STEP_SPEEDS
                                for f in SINE_FREQUENCIES]
        say("steady-state circle")
        report["circle"] = circle(vehicle, car)
    say("braking" + ("" if quick else " (with CommonRoad's multi-body model)"))
    report["braking"] = [braking(vehicle, car, mu, v0, reference=not quick)
                         for v0 in ((15.0,) if quick else BRAKE_SPEEDS)
                         for mu in ((1.0,) if quick else BRAKE_MUS)]
    if not quick:
        say("acceleration")
        report["acceleration"] = acceleration(vehicle, car, reference=True)
        say("braking in a turn")
        report["braking_in_turn"] = braking_in_turn(ScriptedDrive, vehicle, car, True)
        say("power on in a turn")
        report["power_on_in_turn"] = power_on_in_turn(ScriptedDrive, vehicle, car, True)
        say("a friction step in a lane change")
        report["friction_step"] = friction_step(ScriptedDrive, vehicle, car, True)
    checks = _all_checks(report)
    summary = {**_strip(report), "checks": checks, "all_checks_pass": all(checks.values())}
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        write_json(folder / "report.json", {**summary, "provenance": provenance()})
        summary["plots"] = write_plots(report, folder, vehicle.name)
    return summary


def write_plots(report: dict[str, Any], folder: Path, name: str) -> list[str]:
    """The PNG plots (eval/vehicle_plots.py) of a report with its traces, into ``folder``."""
    figures = vehicle_plots.vehicle_figures(report, name, BRAKE_ON, ACCEL_FROM,
                                            limit_panels(report))
    return [save_figure(fig, folder / f"{file_name}.png") for file_name, fig in figures]
