"""What a CommonRoad episode records for the planning score (the first collision's obstacle and
geometry, the route and the progress along it, the ego trace), and the traffic seam: the env
advances its traffic once per control period."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.commonroad.reader import read_scenario, speed_limits
from hrl_mujoco.envs.commonroad.replay import ReplayTraffic, replay_steps
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.eval.planner_score import CollisionGeometry
from hrl_mujoco.sim.recorded_traffic import ReactiveTraffic
from hrl_mujoco.studies.commonroad_study import run_episode

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"
HIGHWAY = SET / "USA_US101-4_1_T-1.xml"


def _env(path, **overrides) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, **overrides)


def test_a_collision_records_the_files_obstacle_and_both_vehicles(tmp_path):
    # The file's car starts 12.75 m behind the ego in the left lane at 23 m/s and moves into
    # the ego's lane; the ego starts at 5 m/s instead of the file's 22 and slows down.
    path = tmp_path / "edited.xml"
    path.write_text(SIMPLE.read_text().replace(
        "<exact>22.0</exact>\n      </velocity>\n      <yawRate>",
        "<exact>5.0</exact>\n      </velocity>\n      <yawRate>", 1))
    env = _env(path)
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step((0, 2))
        if terminated or truncated:
            break
    assert info["termination"] == "collision"
    record = env.episode_record()
    index = env.physics.ego_obstacle_contact()
    other = env.scenario.obstacles[index]
    assert record["collision_obstacle"] == other.id
    geometry = CollisionGeometry(**record["collision_geometry"])
    # The ego at the physics step of the first touch (inside the last control period).
    touch = env.physics.contact_state()
    ego = env.physics.ego() if touch is None else touch[0]
    assert (geometry.ego_x, geometry.ego_y, geometry.ego_speed) == (ego.x, ego.y, ego.speed)
    assert (geometry.other_length, geometry.other_width) == (other.length, other.width)
    assert geometry.other_speed > 20.0 and not geometry.other_static
    gap = math.hypot(geometry.other_x - ego.x, geometry.other_y - ego.y)
    assert gap < 0.5 * (geometry.ego_length + geometry.other_length)
    assert record["drivable_area_ok"]  # a collision, not off the road


def test_a_goal_reached_on_the_highway_completes_its_route():
    env = _env(HIGHWAY)
    record = run_episode(env, 0)
    assert record["termination"] == "goal"
    assert record["collision_obstacle"] is None and record["collision_geometry"] is None
    assert record["drivable_area_ok"]
    assert record["route_length_m"] > 0.0
    assert record["route_progress_m"] == pytest.approx(record["route_length_m"])


def test_the_ego_trace_has_a_sample_per_control_period_with_the_lane_heading():
    env = _env(HIGHWAY)
    run_episode(env, 0)
    trace = env.ego_trace()
    assert len(trace.t) == len(env.trajectory) and trace.t[0] == 0.0
    assert np.diff(trace.t) == pytest.approx(env.config.control.control_period)
    assert np.isfinite(trace.lane_heading).all()
    misalignment = np.angle(np.exp(1j * (trace.yaw - trace.lane_heading)))
    assert np.abs(misalignment).max() < 0.3
    assert np.isnan(trace.speed_limit).all()  # the file has no speed-limit signs


def test_speed_limits_come_from_the_max_speed_elements_of_the_signs():
    def element(name, *values):
        return SimpleNamespace(traffic_sign_element_id=SimpleNamespace(name=name),
                               additional_values=list(values))

    net = SimpleNamespace(traffic_signs=[
        SimpleNamespace(traffic_sign_id=1, traffic_sign_elements=[element("MAX_SPEED", "13.9")]),
        SimpleNamespace(traffic_sign_id=2, traffic_sign_elements=[element("STOP")]),
        SimpleNamespace(traffic_sign_id=3, traffic_sign_elements=[
            element("MAX_SPEED", "22.2"), element("MAX_SPEED", "8.3")]),
    ])
    assert speed_limits(net) == {1: 13.9, 3: 8.3}


def test_the_env_advances_its_traffic_once_per_control_period():
    env = _env(HIGHWAY)
    calls = []

    class CountingReplay(ReplayTraffic):
        def advance(self, step_index, nstep, ego):
            calls.append((step_index, nstep))

    sc, dt = read_scenario(HIGHWAY), env.config.vehicle.physics_dt
    counting = CountingReplay(sc.obstacles, dt, replay_steps(sc, dt))
    env._traffics[0] = counting
    record = run_episode(env, 0)
    substeps = round(env.config.control.control_period / env.config.vehicle.physics_dt)
    assert len(calls) == len(env.trajectory) - 1
    assert calls == [(k * substeps, substeps) for k in range(len(calls))]
    assert record == run_episode(_env(HIGHWAY), 0)  # the replay's episode, unchanged


def test_the_traffic_field_takes_replay_or_reactive():
    assert ScenarioConfig().task.traffic == "replay"
    with pytest.raises(ValueError, match="traffic.*replay, reactive"):
        ScenarioConfig.from_overrides(traffic="crowd")
    config = ScenarioConfig.from_overrides(traffic="reactive")
    env = _env(SIMPLE, config=config)
    env.reset(seed=0)
    assert isinstance(env.traffic, ReactiveTraffic)

