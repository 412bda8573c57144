"""``hrl-mujoco tune-pid``: identify the plants in MuJoCo, design the PID gains with
python-control, validate them back in MuJoCo, write the gains file, a report and plots.

1. Identification: open-loop pedal steps (throttle and brake) at three speeds and steering
   steps at three speeds (hrl_mujoco/studies/experiments.py); first order plus dead time fits for the
   speed loop, actuator lag plus kinematic bicycle for the heading loop (controllers/
   identification.py).
2. Design: SIMC start, then refinement of the ITAE under overshoot, settling, margin and
   actuator-limit constraints, robust over all fits (controllers/design.py).
3. Validation: the same loops closed in MuJoCo with the new gains, against the linear
   prediction; a lane change at each lane-change choice and lane following after it.

The seed draws the operating points (speeds jittered by up to +-0.2 m/s), so a seed gives the
same experiments and the same gains.

Another vehicle than today's car gets an experiment sized from its limits and the rate limits in
both designs (hrl_mujoco/studies/tuning_plan.py); where its steering is rate-limited, the heading spec's
settling time follows the limit and the lateral gains are backed off until the lane changes
meet their overshoot limit in MuJoCo (``lane_change_back_off``).
"""

from __future__ import annotations

import dataclasses
import math
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.base.files import save_figure, write_json
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.controllers.design import InfeasibleSpec, design_heading_loop, design_speed_loop
from hrl_mujoco.controllers.gains import ControllerGains, gains_to_dict, load_gains
from hrl_mujoco.controllers.identification import fit_fopdt, fit_steering_model
from hrl_mujoco.controllers.plants import heading_plant, speed_plant
from hrl_mujoco.controllers.responses import predict_step_response, simulate_discrete_pid
from hrl_mujoco.controllers.specs import HeadingSpec, SpeedSpec
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.planner import (
    CHOICE_NAMES,
    FOLLOW_CHOICES,
    FOLLOW_POINT_DISTANCE,
    LANE_CHANGE,
    LANE_CHANGE_CHOICES,
)
from hrl_mujoco.eval import tuning_plots
from hrl_mujoco.studies import experiments
from hrl_mujoco.studies.tuning_plan import (
    RATE_LIMITED_SETTLING_FACTOR,
    ExperimentPlan,
    heading_minimum_time,
    heading_settling_time,
    lane_change_minimum_distance,
    plan_for,
)

SPEEDS = (2.0, 3.5, 4.7)  # m/s, operating points: 7 to 17 km/h, the scenario's choice speeds
SPEED_JITTER = 0.2  # m/s, the seed moves each operating point by up to this
PEDAL_STEPS = (0.15, -0.1)  # open-loop pedal steps: throttle up, and into the brake
STEER_STEP = 0.03  # rad, open-loop steering step (0.17 to 0.5 m/s^2 lateral at these speeds)
OPEN_LOOP_TIME = 4.0  # s recorded after a step
# Speed loop validation: the step between the two highest follow choice speeds (14 -> 17 km/h).
SPEED_STEP = (FOLLOW_CHOICES[1][1], FOLLOW_CHOICES[0][1])
HEADING_STEP = 0.05  # rad, closed-loop heading step (small: the linear design's regime)
CLOSED_LOOP_TIME = 6.0  # s

# The designs keep the linear control inside the actuator limits for (nearly) the whole step
# (tighter than a 0.5 s bound): the loops then stay in the regime the linear prediction
# describes, and the rate limits (not in the linear model) and the throttle/brake kink rarely
# act. It also bounds the gains, which keeps the steering smooth. The speed loop may touch the
# pedal's limit for its first control period: with the dry-friction brakes the brake steps fit
# a plant of twice the throttle's gain, and the robust design's proportional kick on the set
# point step then reached 1.003 at t = 0 (measured), harmless and over after one period.
SPEED_SPEC = SpeedSpec(step_size=SPEED_STEP[1] - SPEED_STEP[0], overshoot_pct=5.0,
                       settling_time_s=3.0, phase_margin_deg=45.0,
                       saturation_free_after_s=0.05)
# Heading: a 0.25 rad step is about the look-ahead heading error at the start of a sharp lane
# change (measured 0.25 rad with the earlier pairing's 10 m at 17 km/h: a bound to design for).
HEADING_SPEC = HeadingSpec(step_size=0.25, overshoot_pct=5.0, settling_time_s=2.0,
                           phase_margin_deg=45.0, saturation_free_after_s=0.0)
LATERAL_OVERSHOOT_MAX = 0.15  # m, the lane change's overshoot bound
LANE_RMS_MAX = 0.1  # m, the lane-following RMS bound
SETTLING_AGREEMENT = 0.25  # predicted and measured settling times within 25%


@dataclasses.dataclass
class TuneResult:
    gains: ControllerGains
    report: dict[str, Any]
    records: dict[str, Any]
    speed_design: Any
    heading_design: Any
    meets_spec: bool
    control_period: float  # s, the period of the recordings


def _fit_dict(fit) -> dict[str, float]:
    return {k: float(v) for k, v in dataclasses.asdict(fit).items()}


def identify(road: experiments.EmptyRoad, speeds: list[float], records: dict[str, Any],
             plan: ExperimentPlan | None = None) -> tuple[list, list]:
    pedal_steps = PEDAL_STEPS if plan is None else plan.pedal_steps
    steer_step = STEER_STEP if plan is None else plan.steer_step
    speed_fits, steering_fits = [], []
    for v in speeds:
        for step in pedal_steps:
            rec = experiments.speed_step(road, v, step, OPEN_LOOP_TIME)
            fit = fit_fopdt(rec.t, rec.u, rec.y)
            speed_fits.append(fit)
            records.setdefault("speed_open_loop", []).append((v, step, rec, fit))
        rec = experiments.steering_step(road, v, steer_step, OPEN_LOOP_TIME)
        fit = fit_steering_model(rec.t, rec.u, rec.y, rec.speed)
        steering_fits.append(fit)
        records.setdefault("steering_open_loop", []).append((v, rec, fit))
    return speed_fits, steering_fits


def _design_or_best(design_fn, *args, **kwargs):
    try:
        return design_fn(*args, **kwargs), True
    except InfeasibleSpec as exc:
        return exc.design, False


def _designs(speed_fits, steering_fits, speeds, speed_spec, config, start, plan, heading_spec):
    checked = plan.design_with_rate_limits
    speed_design, speed_ok = _design_or_best(
        design_speed_loop, speed_fits, speed_spec, dt=config.control.control_period,
        output_limits=(max(start.longitudinal.output_min, plan.design_pedal_limits[0]),
                       min(start.longitudinal.output_max, plan.design_pedal_limits[1])),
        rate_limit=start.longitudinal.rate_limit if checked else math.inf)
    heading_design, heading_ok = _design_or_best(
        design_heading_loop, steering_fits, speeds, heading_spec,
        dt=config.control.control_period, output_limits=plan.steer_limits,
        rate_limit=min(start.lateral.rate_limit, plan.steer_rate) if checked else math.inf)
    return speed_design, speed_ok, heading_design, heading_ok


def validate(road: experiments.EmptyRoad, gains: ControllerGains, speed_design, heading_design,
             records: dict[str, Any], plan: ExperimentPlan | None = None) -> dict[str, Any]:
    """The designed loops closed in MuJoCo, measured against the specs and the prediction
    (for a rate-limited steering, the discrete law with its rate limit: the linear loop has
    none)."""
    out: dict[str, Any] = {}
    v0, v1 = SPEED_STEP
    rec = experiments.closed_loop_speed_step(road, gains, v0, v1, CLOSED_LOOP_TIME)
    fig = experiments.step_figures(rec.t, rec.y, v0, v1)
    after = rec.t >= 0.5
    limits = (gains.longitudinal.output_min, gains.longitudinal.output_max)
    saturated_late = bool(np.any((rec.u[after] >= limits[1] - 1e-9)
                                 | (rec.u[after] <= limits[0] + 1e-9)))
    # Prediction on the fitted plant nearest this operating point (throttle step, top speed).
    near = min(records["speed_open_loop"], key=lambda e: (e[1] < 0, abs(e[0] - v1)))[3]
    if plan is not None and plan.design_with_rate_limits:
        pred = simulate_discrete_pid(gains.longitudinal, speed_plant(near, 0.0), step=v1 - v0,
                                     t_end=CLOSED_LOOP_TIME, dt=road.dt,
                                     operating_output=near.u0)
    else:
        pred = predict_step_response(gains.longitudinal, speed_plant(near, road.dt),
                                     step=v1 - v0, t_end=CLOSED_LOOP_TIME,
                                     operating_output=near.u0)
    pred_fig = experiments.step_figures(pred.t, pred.y, 0.0, v1 - v0)
    records["speed_closed_loop"] = (rec, pred)
    out["speed_step"] = {
        "from_m_s": v0, "to_m_s": v1, **fig, "saturated_after_0_5_s": saturated_late,
        "predicted_overshoot_pct": pred_fig["overshoot_pct"],
        "predicted_settling_time_s": pred_fig["settling_time_s"],
        "settling_agreement": _agreement(pred_fig["settling_time_s"], fig["settling_time_s"]),
    }
    heading = []
    for v in (SPEEDS[0], SPEEDS[-1]):
        rec = experiments.closed_loop_heading_step(road, gains, v, HEADING_STEP, CLOSED_LOOP_TIME)
        fig = experiments.step_figures(rec.t, rec.y, 0.0, HEADING_STEP)
        near = min(records["steering_open_loop"], key=lambda e: abs(e[0] - v))[2]
        if plan is not None and plan.design_with_rate_limits:
            pred = simulate_discrete_pid(gains.lateral, heading_plant(near, v, 0.0),
                                         step=HEADING_STEP, t_end=CLOSED_LOOP_TIME, dt=road.dt)
        else:
            pred = predict_step_response(gains.lateral, heading_plant(near, v, road.dt),
                                         step=HEADING_STEP, t_end=CLOSED_LOOP_TIME)
        pred_fig = experiments.step_figures(pred.t, pred.y, 0.0, HEADING_STEP)
        records.setdefault("heading_closed_loop", []).append((v, rec, pred))
        heading.append({"speed_m_s": v, **fig,
                        "predicted_overshoot_pct": pred_fig["overshoot_pct"],
                        "predicted_settling_time_s": pred_fig["settling_time_s"],
                        "settling_agreement": _agreement(pred_fig["settling_time_s"],
                                                         fig["settling_time_s"])})
    out["heading_step"] = heading
    changes = []
    cfg = road.config
    for name, (distance, speed) in zip(CHOICE_NAMES[LANE_CHANGE], LANE_CHANGE_CHOICES):
        rec = experiments.closed_loop_lane_change(road, gains, speed, distance, FOLLOW_POINT_DISTANCE)
        x_travel = np.cumsum(rec.speed) * road.dt
        follow = x_travel >= distance
        overshoot = float(max(0.0, rec.y.max() - cfg.road.lane_width))
        rms = float(np.sqrt(np.mean((rec.y[follow] - cfg.road.lane_width) ** 2)))
        records.setdefault("lane_change", []).append((name, rec))
        changes.append({"choice": name, "distance_m": distance, "speed_m_s": speed,
                        "lateral_overshoot_m": overshoot, "follow_rms_m": rms,
                        "peak_steer_rad": float(np.abs(rec.u).max())})
        if plan is not None and plan.rate_limited:
            changes[-1]["minimum_distance_at_rate_limit_m"] = lane_change_minimum_distance(
                cfg.road.lane_width, speed, road.vehicle.wheelbase, plan.steer_rate)
    out["lane_change"] = changes
    out["lane_following"] = lane_following(gains, road.config)
    return out


BACK_OFF_FACTOR = 0.8  # the lateral gains are scaled by this per try
BACK_OFF_TRIES = 10


def lane_change_back_off(road: experiments.EmptyRoad, longitudinal, lateral) -> tuple[Any, float]:
    """A rate-limited steering passes the heading design's step checks with gains that
    overshoot a lane change (the lane change asks more steering rate than the limit gives:
    lane_change_minimum_distance). Scales kp, ki, kd by BACK_OFF_FACTOR until every lane-change
    choice overshoots the target lane by at most LATERAL_OVERSHOOT_MAX in MuJoCo; returns the
    gains and the factor applied (the last tried if none meets it)."""
    for attempt in range(BACK_OFF_TRIES):
        factor = BACK_OFF_FACTOR**attempt
        gains = dataclasses.replace(lateral, kp=lateral.kp * factor, ki=lateral.ki * factor,
                                    kd=lateral.kd * factor)
        both = ControllerGains(longitudinal, gains, {})
        worst = max(float(experiments.closed_loop_lane_change(road, both, speed, distance,
                                                     FOLLOW_POINT_DISTANCE).y.max())
                    - road.config.road.lane_width for distance, speed in LANE_CHANGE_CHOICES)
        if worst <= LATERAL_OVERSHOOT_MAX:
            break
    return gains, factor


LANE_FOLLOWING_EPISODES = 10


def lane_following(gains: ControllerGains, config: ScenarioConfig) -> dict[str, float]:
    """Lateral error to the lane centre while lane following, in real scenario episodes (the
    slot policy, seeds 0..9): every control period of a follow/wait step, and of the follow
    phase after a lane change once the car has reached the target lane."""
    from hrl_mujoco.agent.policies import SlotPolicy
    from hrl_mujoco.envs.lane_change import TRACE_FIELDS, LaneChangeEnv
    from hrl_mujoco.envs.rollout import rollout

    env = LaneChangeEnv(config=config.replace(gains=None))
    env.set_gains(gains)
    col = {name: i for i, name in enumerate(TRACE_FIELDS)}
    errors = []

    def collect(obs, action, next_obs, reward, terminated, truncated, info) -> None:
        for row in info["trace"]:
            lane = round(row[col["y"]] / config.road.lane_width)
            following = (row[col["option"]] == 0
                         or row[col["x"]] >= env.subtrajectory.follow_from_x)
            if following and row[col["speed"]] > 0.5:
                errors.append(row[col["y"]] - lane * config.road.lane_width)

    for _ in rollout(env, SlotPolicy(env.config), range(LANE_FOLLOWING_EPISODES), trace=True,
                     on_step=collect):
        pass
    e = np.asarray(errors)
    return {"rms_m": float(np.sqrt(np.mean(e**2))), "max_abs_m": float(np.abs(e).max()),
            "samples": int(e.size), "episodes": LANE_FOLLOWING_EPISODES}


def _agreement(predicted: float, measured: float) -> float:
    """Relative difference |measured - predicted| / predicted (inf if either never settles)."""
    if not (math.isfinite(predicted) and math.isfinite(measured)) or predicted <= 0:
        return math.inf
    return abs(measured - predicted) / predicted


def _checks(validation: dict[str, Any]) -> dict[str, bool]:
    s = validation["speed_step"]
    checks = {
        "speed_overshoot_le_5pct": s["overshoot_pct"] <= 5.0,
        "speed_settling_le_3s": s["settling_time_s"] <= 3.0,
        "speed_no_saturation_after_0_5s": not s["saturated_after_0_5_s"],
        "speed_settling_agrees_25pct": s["settling_agreement"] <= SETTLING_AGREEMENT,
        "heading_settling_agrees_25pct": all(h["settling_agreement"] <= SETTLING_AGREEMENT
                                             for h in validation["heading_step"]),
        "lane_change_overshoot_le_0_15m": all(c["lateral_overshoot_m"] <= LATERAL_OVERSHOOT_MAX
                                              for c in validation["lane_change"]),
        "lane_following_rms_le_0_1m": validation["lane_following"]["rms_m"] <= LANE_RMS_MAX,
    }
    return checks


def tune(seed: int = 0, config: ScenarioConfig | None = None,
         start_gains: ControllerGains | None = None) -> TuneResult:
    config = config or ScenarioConfig()
    start = start_gains or load_gains()
    rng = np.random.default_rng(seed)
    speeds = [float(v + rng.uniform(-SPEED_JITTER, SPEED_JITTER)) for v in SPEEDS]
    road = experiments.EmptyRoad(config)
    records: dict[str, Any] = {}
    t0 = time.perf_counter()
    plan = plan_for(road.vehicle, config.control.control_period, min(speeds), OPEN_LOOP_TIME,
                    config.vehicle.tyre_friction)
    heading_spec = dataclasses.replace(HEADING_SPEC, settling_time_s=heading_settling_time(
        plan, road.vehicle, HEADING_SPEC.step_size, min(speeds), HEADING_SPEC.settling_time_s))
    speed_fits, steering_fits = identify(road, speeds, records, plan)
    t_identify = time.perf_counter() - t0
    hold = float(np.median([f.u0 for f in speed_fits]))
    speed_spec = dataclasses.replace(SPEED_SPEC, operating_output=hold)
    with np.errstate(over="ignore", invalid="ignore"):  # unstable candidates overflow, rejected
        speed_design, speed_ok, heading_design, heading_ok = _designs(
            speed_fits, steering_fits, speeds, speed_spec, config, start, plan, heading_spec)
    t_design = time.perf_counter() - t0 - t_identify
    # The file keeps the full pedal range (an emergency brake may use it all); the design kept
    # the spec step inside the range the tyres pass.
    longitudinal = dataclasses.replace(speed_design.gains,
                                       output_min=start.longitudinal.output_min,
                                       output_max=start.longitudinal.output_max,
                                       rate_limit=start.longitudinal.rate_limit)
    lateral = dataclasses.replace(heading_design.gains,
                                  rate_limit=min(start.lateral.rate_limit, plan.steer_rate))
    back_off = 1.0
    if plan.rate_limited:
        lateral, back_off = lane_change_back_off(road, longitudinal, lateral)
    provisional = ControllerGains(longitudinal, lateral, {})
    validation = validate(road, provisional, speed_design, heading_design, records, plan)
    checks = _checks(validation)
    t_total = time.perf_counter() - t0
    meets = speed_ok and heading_ok and all(checks.values())
    from importlib.metadata import version

    provenance = {
        "method": "hrl-mujoco tune-pid: MuJoCo step experiments, FOPDT / lag+bicycle fits, "
                  "SIMC start refined for ITAE under specs (python-control), validated in MuJoCo",
        "seed": seed,
        "tool_version": version("hrl-mujoco"),
        "python_control_version": version("control"),
        "mujoco_version": version("mujoco"),
        "python": platform.python_version(),
        "operating_speeds_m_s": speeds,
        "speed_model_median": _fit_dict(_median(speed_fits)),
        "steering_model_median": _fit_dict(_median(steering_fits)),
        "speed_spec": dataclasses.asdict(speed_spec),
        "heading_spec": dataclasses.asdict(heading_spec),
        "meets_spec": meets,
    }
    if plan.design_with_rate_limits:  # a vehicle other than today's car: what it was tuned for
        provenance["vehicle"] = config.vehicle.name
        provenance["experiment_plan"] = dataclasses.asdict(plan)
        provenance["lateral_back_off"] = back_off
    gains = ControllerGains(longitudinal, lateral, provenance)
    report = {
        "seed": seed,
        "operating_speeds_m_s": speeds,
        "identification": {
            "speed": [{"speed_m_s": v, "pedal_step": s, **_fit_dict(f)}
                      for v, s, _, f in records["speed_open_loop"]],
            "steering": [{"speed_m_s": v, **_fit_dict(f)}
                         for v, _, f in records["steering_open_loop"]],
        },
        "vehicle": config.vehicle.name,
        "experiment_plan": dataclasses.asdict(plan),
        "derived_limits": _derived(plan, road.vehicle, speeds, heading_spec, back_off,
                                   config.road.lane_width),
        "design": {"speed": _design_dict(speed_design, speed_ok),
                   "heading": _design_dict(heading_design, heading_ok)},
        "validation": validation,
        "checks": checks,
        "meets_spec": meets,
        "wall_seconds": {"identification": t_identify, "design": t_design, "total": t_total},
        "gains": {"longitudinal": dataclasses.asdict(longitudinal),
                  "lateral": dataclasses.asdict(lateral)},
    }
    return TuneResult(gains, report, records, speed_design, heading_design, meets,
                      config.control.control_period)


def _derived(plan: ExperimentPlan, vehicle, speeds, heading_spec, back_off: float,
             lane_width: float):
    """The figures a rate-limited steering allows, beside the specs asked of it."""
    if not plan.rate_limited:
        return {}
    return {
        "steer_rate_rad_s": plan.steer_rate,
        "heading_step_rad": heading_spec.step_size,
        "heading_minimum_time_s": {f"{v:.3f}": heading_minimum_time(
            heading_spec.step_size, v, vehicle.wheelbase, plan.steer_rate) for v in speeds},
        "heading_settling_spec_s": heading_spec.settling_time_s,
        "heading_settling_rule": f"max({HEADING_SPEC.settling_time_s:g} s, "
                                 f"{RATE_LIMITED_SETTLING_FACTOR:g} x the minimum time at the "
                                 f"lowest speed)",
        "lane_change_minimum_distance_m": {
            name: lane_change_minimum_distance(lane_width, speed, vehicle.wheelbase,
                                               plan.steer_rate)
            for name, (_, speed) in zip(CHOICE_NAMES[LANE_CHANGE], LANE_CHANGE_CHOICES)},
        "lateral_back_off": back_off,
    }


def _median(fits):
    from hrl_mujoco.controllers.identification import combine_fits

    return combine_fits(fits).median


def _design_dict(design, ok: bool) -> dict[str, Any]:
    return {
        "meets_spec": ok and design.meets_spec,
        "failures": list(design.failures),
        "gains": dataclasses.asdict(design.gains),
        "starting_gains_simc": dataclasses.asdict(design.starting_gains),
        "step_info_worst": design.step_info,
        "gain_margin": design.gain_margin,
        "phase_margin_deg": design.phase_margin_deg,
        "gain_crossover_rad_s": design.gain_crossover_rad_s,
        "phase_crossover_rad_s": design.phase_crossover_rad_s,
        "peak_control": design.peak_control,
        "plants": [r.label for r in design.reports],
    }


def write_plots(result: TuneResult, folder: Path) -> list[str]:
    """PNG plots (eval/tuning_plots.py): identified model against MuJoCo, predicted against
    measured closed loops, the lane changes with the tuned gains."""
    figures = tuning_plots.tuning_figures(
        result.records, SPEED_STEP[0], CLOSED_LOOP_TIME, LATERAL_OVERSHOOT_MAX,
        result.control_period)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures:
        fig.tight_layout()
        written.append(save_figure(fig, folder / f"{name}.png"))
    return written


def run_tune_pid(out: str | Path, plots: str | Path | None, report: str | Path | None,
                 seed: int = 0, vehicle: str = "default") -> tuple[dict[str, Any], list[str]]:
    """The whole tool for one vehicle: tune, write the report and plots, and the gains file
    only when every spec is met. Returns (summary, the failed checks: empty when the gains
    were written)."""
    result = tune(seed=seed, config=ScenarioConfig.from_overrides(vehicle=vehicle))
    if report:
        write_json(report, {**result.report, "provenance": provenance()})
    written = write_plots(result, Path(plots)) if plots else []
    summary = {"gains": result.report["gains"], "checks": result.report["checks"],
               "wall_seconds": result.report["wall_seconds"]["total"], "plots": written}
    failed: list[str] = []
    if not result.meets_spec:
        failed = [k for k, ok in result.report["checks"].items() if not ok]
        failed += result.report["design"]["speed"]["failures"]
        failed += result.report["design"]["heading"]["failures"]
        return summary, failed or ["a design did not meet its spec"]
    write_json(out, gains_to_dict(result.gains))
    summary["written"] = str(out)
    return summary, []
