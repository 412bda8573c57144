"""Scenario levels and the fidelity ladder: IDM drivers, platoons, the speed-limit rule, and
CommonRoad's ST and KS models behind the env (checked against known answers and against
CommonRoad's own single-track reference integration)."""

import math

import numpy as np
import pytest

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.envs import planner
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.envs.scenarios import PRESETS, at_speed_limit, scenario_fields
from hrl_mujoco.sim.physics import ScenePhysics
from hrl_mujoco.sim.reduced import ReducedPhysics, footprints_overlap
from hrl_mujoco.sim.reference_models import simulate_single_track
from hrl_mujoco.sim.traffic import IDMDrivers, IDMParams, SpeedProfile, idm_acceleration
from hrl_mujoco.sim.vehicle import G, load_vehicle

IDM = IDMParams(time_headway=1.0, min_gap=2.0, accel=1.0, comfort_decel=1.5, max_decel=4.0)


# --- IDM drivers ---------------------------------------------------------------------------
def test_idm_known_answers():
    assert idm_acceleration(IDM, 0.0, 5.0, math.inf, 0.0) == pytest.approx(1.0)  # free start
    assert idm_acceleration(IDM, 5.0, 5.0, math.inf, 0.0) == pytest.approx(0.0)  # at v0
    # Equilibrium behind a leader at the same speed: s_e = (s0 + v T) / sqrt(1 - (v/v0)^4).
    v, v0 = 3.0, 5.0
    s_e = (2.0 + v * 1.0) / math.sqrt(1.0 - (v / v0) ** 4)
    assert idm_acceleration(IDM, v, v0, s_e, v) == pytest.approx(0.0, abs=1e-12)
    # A stopped car 3 m ahead at 5 m/s: IDM asks for far more than the bound; it gets the bound.
    assert idm_acceleration(IDM, 5.0, 5.0, 3.0, 0.0) == -4.0


def test_idm_driver_reacts_after_its_reaction_delay():
    drivers = IDMDrivers(IDM, reaction_periods=3, servo_time=0.5, car_length=4.5)
    profiles = [SpeedProfile(5.0)]
    commands = []
    for k in range(6):
        # From period 2 on a parked car appears 10 m ahead (bumper gap 5.5 m) in its lane.
        ego_x = 10.0 if k >= 2 else 1e6
        commands.append(drivers.commands(0.0, [0.0], [5.0], [1], profiles, ego_x, 1, 0.0)[0])
    assert commands[:5] == [pytest.approx(5.0)] * 5  # periods 0..4 still see the free road
    assert commands[5] == pytest.approx(5.0 - 4.0 * 0.5)  # period 5 (2 + 3): full braking


def test_a_platoon_is_observed_as_the_cars_behind_and_ahead_of_the_ego():
    env = LaneChangeEnv(scenario="dense")
    assert env.config.traffic.target_lane_cars == 14 and env.physics.model.nu >= 15
    obs, _ = env.reset(seed=3)
    for _ in range(4):
        d_a, d_b = float(obs[7]), float(obs[11])
        assert d_a <= 0.0 < d_b  # car A: nearest behind (or beside), car B: nearest ahead
        xs = [env.physics.traffic_x(i) for i in range(1, 15)]
        behind = [x for x in xs if x <= 0.0 + env.physics.ego().x]
        assert d_a == pytest.approx(max(behind) - env.physics.ego().x, abs=1e-4)
        obs, *_ = env.step((0, 2))


def test_the_paper_scenario_keeps_its_two_named_cars():
    env = LaneChangeEnv()
    obs, _ = env.reset(seed=0)
    assert obs[7] == pytest.approx(env.config.traffic.car_a_offset)  # car A beside the ego
    assert obs[11] == pytest.approx(env.config.traffic.car_a_offset + env.config.traffic.car_b_gap)


# --- the speed-limit rule ------------------------------------------------------------------
def test_choices_scale_with_the_speed_limit_and_keep_their_time_headways():
    paper, fast = planner.choice_table(), planner.choice_table(50.0 / 3.6)
    assert paper.lane_change == planner.LANE_CHANGE_CHOICES  # k = 1 exactly
    k = (50.0 / 3.6) / (17.0 / 3.6)
    for (d0, v0), (d1, v1) in zip(paper.lane_change + paper.follow[:2],
                                  fast.lane_change + fast.follow[:2]):
        assert v1 == pytest.approx(k * v0) and d1 / v1 == pytest.approx(d0 / v0)
    assert fast.follow_point_distance == pytest.approx(16.0 * k)
    fields = at_speed_limit(50.0 / 3.6)
    assert fields["goal_distance"] == pytest.approx(90.0 * k)
    assert fields["reward_progress"] * fields["goal_distance"] == pytest.approx(5.0 * 90.0)
    ScenarioConfig.from_overrides(**fields)  # a valid scenario


def test_every_preset_is_a_valid_scenario_and_names_are_refused_with_the_known_ones():
    for name in PRESETS:
        ScenarioConfig.from_overrides(**scenario_fields(name))
    assert scenario_fields("icy")["tyre_friction"] == 0.2
    with pytest.raises(ValueError, match="paper, dense, urban50, wet, icy"):
        scenario_fields("highway")
    with pytest.raises(ValueError, match="mujoco, single_track, kinematic"):
        ScenarioConfig.from_overrides(dynamics="bullet")
    with pytest.raises(ValueError, match="speed_limit"):
        ScenarioConfig.from_overrides(control="direct", speed_limit=10.0)


# --- the reduced models --------------------------------------------------------------------
def _reduced(dynamics: str, mu: float = 1.0) -> ReducedPhysics:
    cfg = ScenarioConfig.from_overrides(road_length=2000.0)
    phys = ReducedPhysics(cfg.road.lane_width, cfg.road.road_length, cfg.road.road_start, cfg.vehicle.physics_dt,
                          load_vehicle("default"), cfg.control.control_period, cfg.traffic.target_lane_cars,
                          dynamics=dynamics)
    phys.set_conditions(mu, 1.0)
    return phys


def _drive(phys: ReducedPhysics, v0: float, seconds: float, steer: float = 0.0,
           brake: float = 0.0) -> list[tuple[float, float, float, float]]:
    """(t, speed, yaw rate, x) every 50 ms, the throttle off (rolling resistance only)."""
    phys.reset(v0, [1e4, 1e4 + 10, 1e4 + 20], [0.0, 0.0, 0.0])
    out = []
    for _ in range(round(seconds / 0.05)):
        phys.set_ego_controls(steer, 0.0, brake)
        phys.step(10)
        ego = phys.ego()
        out.append((phys.time, ego.speed, ego.yaw_rate, ego.x))
    return out


def test_single_track_matches_commonroads_reference_integration_after_a_step_steer():
    phys = _reduced("single_track")
    delta = 0.02
    trace = np.array(_drive(phys, 15.0, 3.0, steer=delta))
    # CommonRoad's ST on the same car, driven by our steering (the lag after the step).
    t = np.concatenate([[0.0], trace[:, 0]])
    wheel = delta * (1.0 - np.exp(-t / 0.043))
    reference = simulate_single_track(phys.car, t, wheel, v0=15.0)
    ours_steady = trace[-1, 2] * 15.0 / trace[-1, 1]  # at the reference's speed
    theirs_steady = float(reference["yaw_rate"][-1])
    assert ours_steady == pytest.approx(theirs_steady, rel=0.01)
    # ST here is neutral-steering (both axles' stiffness per unit load equal): r = v delta / L.
    assert theirs_steady == pytest.approx(15.0 * delta / phys.wheelbase, rel=0.01)


def test_kinematic_model_turns_on_its_geometry():
    phys = _reduced("kinematic")
    delta = 0.05
    trace = _drive(phys, 10.0, 2.0, steer=delta)
    _, v, r, _ = trace[-1]
    beta = math.atan(math.tan(delta) * phys.car.b / phys.wheelbase)
    assert r == pytest.approx(v * math.cos(beta) * math.tan(delta) / phys.wheelbase, rel=1e-3)


def test_single_track_brakes_at_the_friction_limit_and_kinematic_ignores_it():
    for mu in (1.0, 0.5):
        stop = _drive(_reduced("single_track", mu), 15.0, 6.0, brake=1.0)
        distance = next(x for _, v, _, x in stop if v <= 0.0)
        # 15^2 / (2 mu g), shortened a little by the rolling resistance.
        assert distance == pytest.approx(15.0 ** 2 / (2.0 * mu * G), rel=0.03)
    stop = _drive(_reduced("kinematic", 0.5), 15.0, 6.0, brake=1.0)
    distance = next(x for _, v, _, x in stop if v <= 0.0)
    car = load_vehicle("default")
    decel = car.brake_torque / (car.mass * car.wheel_radius)  # 13 m/s^2: no tyres to limit it
    assert distance == pytest.approx(15.0 ** 2 / (2.0 * decel), rel=0.05)


def test_single_track_stops_from_a_crawl_on_hard_braking_without_turning():
    # Full brake from 0.5-2 m/s, the wheel turned a little: the speed falls by up to half within
    # a control period, where ST's yaw-and-sideslip mode is stiffest; an RK4 step sized for the
    # period's first speed diverged there (a yaw of 1.1 rad within 0.15 s in a scenario file).
    for v0 in (0.5, 1.0, 2.0):
        for steer in (0.05, -0.1):
            phys = _reduced("single_track")
            trace = _drive(phys, v0, 1.0, steer=steer, brake=1.0)
            assert trace[-1][1] == 0.0
            ego = phys.ego()
            # At most the kinematic turn over the stopping distance (v0^2 / 2 mu g < 0.21 m).
            assert abs(ego.yaw) <= 0.21 * abs(math.tan(steer)) / phys.wheelbase + 1e-3
            assert all(math.isfinite(x) for x in phys._x)


def test_footprint_overlap_by_separating_axes():
    # Axis-aligned neighbours: touching at 4.5 m centre distance for 4.5 m long cars.
    assert footprints_overlap(0, 0, 0, 2.25, 0.9, 4.4, 0, 2.25, 0.9)
    assert not footprints_overlap(0, 0, 0, 2.25, 0.9, 4.6, 0, 2.25, 0.9)
    # Rotated 45 degrees: a corner reaches x = 2.25 cos45 + 0.9 sin45 = 2.23 m, at
    # y = 2.25 sin45 - 0.9 cos45 = 0.95 m: inside a 2 m wide box whose face is at 2.2 m, not
    # at 2.3 m, and not inside a 1.8 m wide one.
    yaw = math.pi / 4
    assert footprints_overlap(0, 0, yaw, 2.25, 0.9, 2.2 + 2.25, 0, 2.25, 1.0)
    assert not footprints_overlap(0, 0, yaw, 2.25, 0.9, 2.3 + 2.25, 0, 2.25, 1.0)
    assert not footprints_overlap(0, 0, yaw, 2.25, 0.9, 2.2 + 2.25, 0, 2.25, 0.9)
    # Diagonal neighbour that only the rotated rectangle's own axes separate.
    assert not footprints_overlap(0, 0, yaw, 2.25, 0.1, 2.0, -2.0, 0.5, 0.5)


def test_reduced_env_is_reproducible_and_finishes_the_lane_change():
    for dynamics in ("single_track", "kinematic"):
        env = LaneChangeEnv(dynamics=dynamics)
        first, second = (next(rollout(env, SlotPolicy(env.config), [5], trace=True))
                         for _ in range(2))
        assert first.success and first.trace == second.trace
        assert env.physics.traffic_x(1) > 0.0  # traffic moved


def test_reduced_model_draws_its_state_into_the_scene():
    env = LaneChangeEnv(dynamics="kinematic")
    env.reset(seed=0)
    env.step((1, 1))
    ego = env.physics.ego()
    data = env.physics.data  # syncs
    body = env.physics.model.body("ego/").id
    assert data.xpos[body][0] == pytest.approx(ego.x, abs=1e-6)
    assert data.xpos[body][1] == pytest.approx(ego.y, abs=1e-6)


def test_collision_by_footprint_when_there_are_no_contacts():
    env = LaneChangeEnv(dynamics="kinematic", obstacle_distance_min=12.0,
                        obstacle_distance_max=12.0, ego_start_speed=4.0)
    env.reset(seed=0)
    _, _, terminated, _, info = env.step((0, 0))  # drive straight into the parked car
    assert terminated and info["termination"] == "collision"
    phys = env.physics
    gap = phys.traffic_x(0) - phys.ego().x - 2.0 * phys.ego_half_extents[0]
    assert gap <= 0.0  # ... at the moment the footprints touch, not before


def test_mujoco_geometry_is_one_source_for_the_reference_and_reduced_models():
    scene = ScenePhysics(3.5, 160.0, -30.0, 0.005)
    assert _reduced("single_track").car == scene.car_geometry()


def test_observe_pose_appends_the_lateral_position_and_heading():
    env = LaneChangeEnv(observe_pose=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (16,) and obs.shape == (16,)
    obs, *_ = env.step((1, 1))  # a lane change: the ego ends near the target lane's centre
    ego = env.physics.ego()
    assert obs[14] == pytest.approx(ego.y, abs=1e-5) and obs[15] == pytest.approx(ego.yaw, abs=1e-6)
    assert obs[14] == pytest.approx(env.config.road.lane_width, abs=0.3)
    assert LaneChangeEnv().observation_space.shape == (14,)  # the paper's state by default
