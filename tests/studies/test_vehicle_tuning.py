"""tune-pid on every vehicle: the experiment sized from the vehicle, the figures a rate-limited
steering allows, the committed per-vehicle gains and which gains file a run uses."""

import dataclasses
import json
import math

import numpy as np
import pytest

from hrl_mujoco.base.files import write_json
from hrl_mujoco.cli import main
from hrl_mujoco.controllers.gains import (
    DEFAULT_GAINS_PATH,
    GAINS_DIR,
    committed_gains_path,
    gains_to_dict,
    load_gains,
    vehicle_gains_path,
)
from hrl_mujoco.controllers.identification import fit_fopdt, fit_steering_model
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.sim.vehicle import COMMONROAD_SETS, DEFAULT, load_vehicle
from hrl_mujoco.studies import experiments, tuning
from hrl_mujoco.studies.tuning_plan import (
    drive_acceleration,
    heading_minimum_time,
    lane_change_minimum_distance,
    plan_for,
)

PRESETS = tuple(COMMONROAD_SETS)


def test_the_default_car_keeps_todays_experiment():
    plan = plan_for(DEFAULT, 0.05, 1.8, tuning.OPEN_LOOP_TIME)
    assert plan.pedal_steps == tuning.PEDAL_STEPS == (0.15, -0.1)
    assert plan.steer_step == tuning.STEER_STEP == 0.03
    assert plan.steer_limits == (-0.6, 0.6) and plan.steer_rate == 3.0
    assert not plan.rate_limited and not plan.design_with_rate_limits
    assert plan.design_pedal_limits == (-1.0, 1.0)


@pytest.mark.parametrize("name", PRESETS)
def test_a_preset_gets_steps_of_the_default_cars_acceleration_that_keep_it_moving(name):
    v = load_vehicle(name)
    plan = plan_for(v, 0.05, 1.8, 4.0)
    # CommonRoad's 11.5 m/s^2 drive: 0.0312 of pedal is today's car's 0.15 x 2.39 m/s^2.
    assert plan.pedal_steps[0] * drive_acceleration(v) == pytest.approx(0.15 * 2.3923, rel=1e-4)
    assert plan.pedal_steps[0] == pytest.approx(0.0312, abs=1e-4)
    assert plan.step_accelerations[1] == pytest.approx(-1.8 / 8.0)  # stops in 8 s, not 4
    assert plan.steer_step == pytest.approx(0.02)  # 0.4 rad/s x 0.05 s
    assert plan.steer_limits == (-v.steer_max, v.steer_max) and plan.steer_rate == 0.4


def test_a_preset_identifies_physical_plants():
    """bmw_320i at 2 m/s (today's car's experiment stops it with the brake step and fits
    K = 21, tau = 0.9 s, theta = 0.23 s there): both pedal steps give the drive's acceleration
    per pedal unit, the steering step the wheelbase and a lag of tens of ms."""
    road = experiments.EmptyRoad(ScenarioConfig.from_overrides(vehicle="bmw_320i"))
    plan = plan_for(road.vehicle, 0.05, 2.0, 4.0)
    per_pedal = []
    for step in plan.pedal_steps:
        rec = experiments.speed_step(road, 2.0, step, 4.0)
        assert rec.y.min() > 0.9  # the car keeps moving
        fit = fit_fopdt(rec.t, rec.u, rec.y)
        assert fit.normalized_rms < 0.001
        per_pedal.append(fit.K / fit.tau)
    # 4325 N m / 0.344 m / 1093 kg = 11.5 m/s^2 per unit pedal, less the tyres' slip losses.
    assert per_pedal == pytest.approx([11.0, 11.0], rel=0.02)
    rec = experiments.steering_step(road, 2.0, plan.steer_step, 4.0)
    fit = fit_steering_model(rec.t, rec.u, rec.y, rec.speed)
    assert fit.L == pytest.approx(road.vehicle.wheelbase, rel=0.01)
    assert 0.01 < fit.tau + fit.theta < 0.06


def test_the_rate_limited_figures_against_a_simulated_bang_bang():
    rate, wheelbase, v = 0.4, 2.579, 3.611
    # Heading: the steering up and down at the rate limit turns by rate T^2 / 4 x v / L.
    t = heading_minimum_time(0.25, 2.0, wheelbase, rate)
    assert rate * t**2 / 4.0 * 2.0 / wheelbase == pytest.approx(0.25)
    assert t == pytest.approx(1.796, abs=1e-3)
    # Lane change: integrate y''' = +-J (J = v^2 rate / L) over the four quarters.
    d = lane_change_minimum_distance(3.5, v, wheelbase, rate)
    total = d / v
    n = 40000
    dt = total / n
    jerk = v**2 * rate / wheelbase
    y = yd = ydd = 0.0
    for k in range(n):
        quarter = int(4 * (k + 0.5) / n)
        ydd += (jerk if quarter in (0, 3) else -jerk) * dt
        yd += ydd * dt
        y += yd * dt
    assert y == pytest.approx(3.5, rel=1e-3) and abs(yd) < 1e-3 and abs(ydd) < 1e-6
    assert d == pytest.approx(13.76, abs=0.01)  # the scenario's sharp choice plans 10 m


@pytest.mark.parametrize("name", PRESETS)
def test_committed_preset_gains_meet_the_checks_in_mujoco(name):
    path = GAINS_DIR / f"gains_{name}.json"
    gains = load_gains(path)
    p = gains.provenance
    assert p["vehicle"] == name and p["meets_spec"] is True
    assert gains.lateral.rate_limit == 0.4
    assert gains.lateral.output_max == load_vehicle(name).steer_max
    # The identified plants the MPC is built from are the vehicle's, not today's car's.
    assert p["speed_model_median"]["K"] / p["speed_model_median"]["tau"] == pytest.approx(
        11.0, rel=0.03)
    assert p["steering_model_median"]["L"] == pytest.approx(load_vehicle(name).wheelbase,
                                                            rel=0.01)
    road = experiments.EmptyRoad(ScenarioConfig.from_overrides(vehicle=name))
    rec = experiments.closed_loop_speed_step(road, gains, *tuning.SPEED_STEP, duration=6.0)
    fig = experiments.step_figures(rec.t, rec.y, *tuning.SPEED_STEP)
    assert fig["overshoot_pct"] <= 5.0 and fig["settling_time_s"] <= 3.0
    for distance, speed in tuning.LANE_CHANGE_CHOICES:
        lc = experiments.closed_loop_lane_change(road, gains, speed, distance, 16.0)
        assert lc.y.max() - 3.5 <= tuning.LATERAL_OVERSHOOT_MAX
    # Today's car's gains on the same car overshoot the sharp lane change by metres.
    lc = experiments.closed_loop_lane_change(road, load_gains(), *tuning.LANE_CHANGE_CHOICES[0][::-1],
                                    16.0)
    assert lc.y.max() - 3.5 > 1.0


@pytest.mark.slow
def test_tune_pid_for_a_preset_meets_every_check_and_gives_its_committed_gains(tmp_path):
    """The whole tool on the BMW 320i (rate-limited steering, a strong drive): every check
    met, and the gains equal the committed file (minutes: the slow run only)."""
    summary, failed = tuning.run_tune_pid(tmp_path / "bmw.json", None, None, 0, "bmw_320i")
    assert failed == [] and all(summary["checks"].values())
    mine = json.loads((tmp_path / "bmw.json").read_text())
    committed = json.loads(committed_gains_path("bmw_320i").read_text())
    for loop in ("longitudinal", "lateral"):
        assert_same_gains(mine[loop], committed[loop])


def assert_same_gains(mine: dict, committed: dict) -> None:
    """Equal gains up to the CPU's floating point: the identification and the design run
    numpy and OpenBLAS, whose SIMD paths differ by CPU (on an AVX2 machine the BMW's gains
    part from the committed ones at 5e-9 relative, and at 3e-8 with numpy's AVX2 and FMA3
    paths switched off, from the same code), so the gains agree to 1e-6, not to the bit."""
    assert_same_record(mine, committed, "gains")


@pytest.mark.slow
def test_tune_pid_for_the_default_car_gives_the_committed_gains(tmp_path):
    result = tuning.tune(seed=0)
    assert result.meets_spec
    write_json(tmp_path / "gains.json", gains_to_dict(result.gains))
    mine = json.loads((tmp_path / "gains.json").read_text())
    committed = json.loads(DEFAULT_GAINS_PATH.read_text())
    assert_same_gains(mine["lateral"], committed["lateral"])
    # The committed speed gains were designed from plants whose dead time was a rounding error
    # above 0 (1.8e-17 s and less in results/pid/report.json), Pade-approximated; tune-pid
    # takes such a delay as none (controllers/plants.py NEGLIGIBLE_DELAY_S) and lands 0.19%
    # (kp) and 0.66% (ki) from them, with no derivative (the committed one is 28 us long).
    for key in ("kp", "ki"):
        assert mine["longitudinal"][key] == pytest.approx(committed["longitudinal"][key],
                                                          rel=0.01), key
    assert mine["longitudinal"]["kd"] / mine["longitudinal"]["kp"] < 1e-4
    versions = ("tool_version", "python_control_version", "mujoco_version", "python")
    assert_same_record({k: v for k, v in mine["provenance"].items() if k not in versions},
                       {k: v for k, v in committed["provenance"].items() if k not in versions})


def assert_same_record(mine, committed, where: str = "provenance") -> None:
    """Equal records, their floats to 1e-6 (the fitted models follow the CPU's floating
    point as the gains do: assert_same_gains)."""
    if isinstance(committed, dict):
        assert mine.keys() == committed.keys(), where
        for key in committed:
            assert_same_record(mine[key], committed[key], f"{where}.{key}")
    elif isinstance(committed, list):
        assert len(mine) == len(committed), where
        for i, (a, b) in enumerate(zip(mine, committed)):
            assert_same_record(a, b, f"{where}[{i}]")
    elif isinstance(committed, float):
        assert mine == pytest.approx(committed, rel=1e-6, abs=1e-12), where
    else:
        assert mine == committed, where


def test_the_env_runs_with_the_vehicles_own_gains(tmp_path):
    env = LaneChangeEnv()
    assert env.gains == load_gains() and env.gains_file == "controllers/default_gains.json"
    env.close()
    env = LaneChangeEnv(vehicle="bmw_320i")
    assert env.gains == load_gains(GAINS_DIR / "gains_bmw_320i.json")
    assert env.gains_file == "controllers/gains_bmw_320i.json"
    env.close()
    # The MPC plans with the vehicle's identified plants.
    env = LaneChangeEnv(vehicle="bmw_320i", controller="mpc")
    model = env.controller.tracker.mpc.speed_model
    own = load_gains(GAINS_DIR / "gains_bmw_320i.json").provenance["speed_model_median"]
    assert model.K == own["K"] and model.tau == own["tau"]
    assert model.K != load_gains().provenance["speed_model_median"]["K"]
    env.close()
    env = LaneChangeEnv(vehicle="bmw_320i", gains=str(DEFAULT_GAINS_PATH))
    assert env.gains == load_gains() and env.gains_file == "controllers/default_gains.json"
    env.close()
    # A vehicle file's own gains: <name>.gains.json beside it.
    car = tmp_path / "heavy.json"
    car.write_text(json.dumps({"base": "ford_escort", "mass": 2000.0}))
    assert vehicle_gains_path(str(car)) == DEFAULT_GAINS_PATH
    own = dataclasses.replace(load_gains(), provenance={"vehicle": str(car)})
    (tmp_path / "heavy.gains.json").write_text(json.dumps(gains_to_dict(own)))
    env = LaneChangeEnv(vehicle=str(car))
    assert env.gains_file == str(tmp_path / "heavy.gains.json")
    assert env.gains.provenance == {"vehicle": str(car)}
    env.close()


def test_evaluate_says_which_gains_it_used(tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--method", "slot-pid", "--vehicle", "ford_escort",
                 "--episodes", "1", "--json", str(out)]) == 0
    capsys.readouterr()
    metrics = json.loads(out.read_text())
    assert metrics["gains_file"] == "controllers/gains_ford_escort.json"
    assert metrics["episodes"] == 1 and not math.isnan(metrics["success_rate"])


@pytest.mark.slow
def test_rate_limited_heading_design_checks_the_rate_limited_law():
    """The same plant: without the limit the design may kick the steering at will; with
    0.4 rad/s its figures are those of the discrete law with the limit, which the gains meet."""
    from hrl_mujoco.controllers.design import design_heading_loop
    from hrl_mujoco.controllers.identification import SteeringFit
    from hrl_mujoco.controllers.responses import simulate_discrete_pid
    from hrl_mujoco.controllers.specs import HeadingSpec

    fit = SteeringFit(L=2.58, tau=0.02, theta=0.02, rms_error=0.0, normalized_rms=0.0)
    spec = HeadingSpec(step_size=0.25, overshoot_pct=5.0, settling_time_s=3.6,
                       saturation_free_after_s=0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        d = design_heading_loop(fit, [2.0, 4.5], spec, output_limits=(-1.066, 1.066),
                                rate_limit=0.4)
    assert d.meets_spec and d.gains.rate_limit == 0.4
    assert all(r.saturates for r in d.reports)  # the discrete law was checked on each plant
    for i in range(len(d.reports)):
        sim = simulate_discrete_pid(d.gains, d.bare_plants[i], step=spec.step_size,
                                    t_end=d.horizon_s, dt=d.dt)
        assert np.all(np.abs(np.diff(sim.u)) <= 0.4 * 0.05 + 1e-12)
        assert experiments.step_figures(sim.t, sim.y, 0.0, 0.25)["settling_time_s"] <= 3.6
