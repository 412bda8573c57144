"""CommonRoad scenario files on the MuJoCo scene: the replay, the start state, collisions, the
rule reaching a goal, drawing files per episode, lane geometry, rendering."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hrl_mujoco  # noqa: F401  (registers the envs)
from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.envs.commonroad.env import OBS_SIZE, CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
HIGHWAY = SET / "USA_US101-3_3_T-1.xml"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"


def _env(path) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path)


def _file_states(path):
    """Obstacles and the planning problem as commonroad-io reads them (not through ours)."""
    from commonroad.common.reader.file_reader_xml import XMLFileReader

    scenario, problems = XMLFileReader(path).open()
    return scenario, next(iter(problems.planning_problem_dict.values()))


def test_replay_matches_the_files_recorded_states():
    env = _env(HIGHWAY)
    env.reset(seed=0)
    scenario, _ = _file_states(HIGHWAY)
    phys = env.physics
    per_step = round(scenario.dt / env.config.vehicle.physics_dt)  # 20 physics steps per 0.1 s
    ids = [o.id for o in env.scenario.obstacles]
    checked = 0
    for time_step in (0, 10, 25):
        phys.step(time_step * per_step - phys.step_index)
        assert phys.step_index == time_step * per_step
        for k, oid in enumerate(ids):
            state = scenario.obstacle_by_id(oid).state_at_time(time_step)
            if state is None:
                continue
            x, y, yaw = phys.obstacle_pose(k)
            assert x == pytest.approx(float(state.position[0]), abs=1e-9)
            assert y == pytest.approx(float(state.position[1]), abs=1e-9)
            assert math.remainder(yaw - float(state.orientation), 2 * math.pi) == \
                pytest.approx(0.0, abs=1e-9)
            checked += 1
    assert checked >= 30  # 12 recorded vehicles, most of them present at the three steps


def test_ego_starts_at_the_planning_problems_initial_state():
    env = _env(HIGHWAY)
    env.reset(seed=0)
    _, problem = _file_states(HIGHWAY)
    init = problem.initial_state
    ego = env.physics.ego()
    assert ego.x == pytest.approx(float(init.position[0]), abs=1e-9)
    assert ego.y == pytest.approx(float(init.position[1]), abs=1e-9)
    assert ego.yaw == pytest.approx(float(init.orientation), abs=1e-9)
    assert ego.speed == pytest.approx(float(init.velocity), abs=1e-6)
    assert ego.speed == pytest.approx(9.65, abs=1e-6)


def test_a_start_perturbation_moves_the_start_sideways_and_in_speed_with_the_seed():
    """Off by default (above); on, each seed gives its own start within the bounds, on the
    road, across the file's heading, and the same start again for the same seed."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=HIGHWAY, start_offset_max=0.5, start_speed_spread=2.0)
    _, problem = _file_states(HIGHWAY)
    init = problem.initial_state
    x0, y0, yaw0 = float(init.position[0]), float(init.position[1]), float(init.orientation)
    starts = []
    for seed in range(6):
        env.reset(seed=seed)
        ego = env.physics.ego()
        along = (ego.x - x0) * math.cos(yaw0) + (ego.y - y0) * math.sin(yaw0)
        across = -(ego.x - x0) * math.sin(yaw0) + (ego.y - y0) * math.cos(yaw0)
        assert along == pytest.approx(0.0, abs=1e-9)
        assert abs(across) <= 0.5 + 1e-9
        assert abs(ego.speed - 9.65) <= 2.0 + 1e-6
        assert ego.yaw == pytest.approx(yaw0, abs=1e-9)
        starts.append((round(across, 9), round(ego.speed, 6)))
    assert len(set(starts)) == 6  # every seed its own start
    env.reset(seed=4)
    ego = env.physics.ego()
    again = -(ego.x - x0) * math.sin(yaw0) + (ego.y - y0) * math.cos(yaw0)
    assert (round(again, 9), round(ego.speed, 6)) == starts[4]


def test_the_lane_change_env_refuses_the_commonroad_start_perturbation():
    with pytest.raises(ValueError, match="start_offset_max.*CommonRoad scenario files only"):
        gym.make("hrl_mujoco/LaneChange-v0", start_offset_max=0.3)


def test_gym_make_and_observation_size():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make("hrl_mujoco/CommonRoad-v0", scenario=str(SIMPLE))
    obs, info = env.reset(seed=0)
    assert obs.shape == (OBS_SIZE,) and obs.dtype == np.float32
    assert obs[0] == pytest.approx(22.0, abs=1e-4)  # the file's initial speed
    assert abs(obs[3]) < 1e-6  # the ego starts on the lane's centre line (y 0)
    assert info["scenario_id"] == "ZAM_Tutorial-1_1_T-1"


def test_rule_reaches_the_goal_on_a_simple_file_and_repeats_with_the_seed():
    records = []
    for _ in range(2):
        env = _env(SIMPLE)
        env.reset(seed=3)
        while True:
            _, _, terminated, truncated, _ = env.step(commonroad_rule(env))
            if terminated or truncated:
                break
        records.append(env.episode_record())
    assert records[0]["termination"] == "goal"
    assert records[0] == records[1]


def _edited(tmp_path: Path, old: str, new: str, name: str = "edited.xml") -> Path:
    text = SIMPLE.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_recorded_car_running_into_the_ego_is_a_mujoco_contact(tmp_path):
    # The file's car starts 12.75 m behind the ego in the left lane at 23 m/s and moves into
    # the ego's lane; the ego starts at 5 m/s instead of the file's 22 and slows down.
    path = _edited(tmp_path, "<exact>22.0</exact>\n      </velocity>\n      <yawRate>",
                   "<exact>5.0</exact>\n      </velocity>\n      <yawRate>")
    env = _env(path)
    env.reset(seed=0)
    assert env.physics.ego().speed == pytest.approx(5.0, abs=1e-6)
    while True:
        _, _, terminated, truncated, info = env.step((0, 2))
        if terminated or truncated:
            break
    assert info["termination"] == "collision"
    assert env.physics.ego_obstacle_contact() is not None


def test_polyline_projection_and_curvature_on_a_circle():
    from hrl_mujoco.envs.commonroad.lanes import Polyline

    theta = np.linspace(0.0, 3.0, 301)  # radius 50 m, counter-clockwise (a left turn)
    line = Polyline(np.stack([50.0 * np.cos(theta), 50.0 * np.sin(theta)], axis=1))
    for a in np.linspace(0.2, 2.8, 27):  # in order, as the control loop asks
        s, d = line.project(48.0 * np.cos(a), 48.0 * np.sin(a))
        assert s == pytest.approx(50.0 * a, abs=0.02)  # on chords of 0.5 m: 50 a within 2 cm
        assert d == pytest.approx(2.0, abs=0.01)  # inside the turn is left of the line
        assert line.curvature(s) == pytest.approx(1.0 / 50.0, rel=1e-3)
    s, d = line.project(60.0, -5.0)  # before the start: the first segment extended
    assert s == pytest.approx(-5.0, abs=0.1) and d == pytest.approx(-10.0, abs=0.1)


def test_a_lines_first_projection_finds_its_nearest_point_where_it_curves_back():
    # A loop of radius 20 m that ends 20 degrees short of its start: a point by its end lies
    # within a few segments of the start too, and a fresh line has no last answer to search
    # around.
    from hrl_mujoco.envs.commonroad.lanes import Polyline

    theta = np.radians(np.arange(0.0, 341.0, 5.0))
    points = np.stack([20.0 * np.cos(theta), 20.0 * np.sin(theta)], axis=1)
    a = math.radians(335.0)
    s, d = Polyline(points).project(19.0 * math.cos(a), 19.0 * math.sin(a))
    assert s == pytest.approx(20.0 * a, abs=0.1) and d == pytest.approx(1.0, abs=0.05)


def test_elements_not_modelled_are_listed_once_when_the_env_is_made():
    with pytest.warns(UserWarning) as caught:
        CommonRoadEnv(scenario=SET / "FRA_Anglet-1_1_T-1.xml")
    messages = [str(w.message) for w in caught if "not modelled" in str(w.message)]
    expected = (f"scenario file {SET / 'FRA_Anglet-1_1_T-1.xml'}: not modelled, "
                "ignored: 2 traffic sign(s); 1 intersection(s)")
    assert messages == [expected]


def test_a_list_of_files_draws_one_per_episode_with_the_seed():
    files = [SIMPLE, SET / "FRA_Anglet-1_1_T-1.xml"]
    drawn = []
    for _ in range(2):
        env = _env(files)
        drawn.append([env.reset(seed=k)[1]["scenario_id"] for k in range(8)])
    assert drawn[0] == drawn[1]
    assert set(drawn[0]) == {"ZAM_Tutorial-1_1_T-1", "FRA_Anglet-1_1_T-1"}


def test_rgb_array_list_gives_a_frame_per_control_period(backend):
    env = CommonRoadEnv(scenario=SIMPLE, render_mode="rgb_array_list", width=160, height=120)
    env.reset(seed=0)
    env.step((0, 1))
    frames = env.render()
    periods = round(env.physics.time / env.config.control.control_period)
    assert len(frames) == periods + 1  # the reset's frame, then one per control period
    assert frames[0].shape == (120, 160, 3) and frames[0].dtype == np.uint8
    assert frames[-1].std() > 5.0  # a drawn scene, not a blank frame
    env.close()


@pytest.mark.parametrize("sideslip", [True, False], ids=["sideslip", "heading"])
def test_the_tracked_car_holds_a_junction_turns_line(monkeypatch, sideslip):
    # DEU_Muc-14_1's junction turns (radius 5-10 m) with the planner: the offset from the
    # planned path at the control periods in bends (|curvature| > 0.03 1/m) against the
    # curvature. Held to the lane's heading, the centre of gravity drifts to the inside
    # (b k x the 4 m look-ahead at low speed); held to the heading less the sideslip, it
    # stays on the line.
    from hrl_mujoco.agent.commonroad_planner import PdmPlanner, planner_config
    from hrl_mujoco.controllers.tracking import SideslipEstimate, WaypointTracker
    from hrl_mujoco.studies.commonroad_study import run_episode

    real = Path(__file__).resolve().parents[2] / "results" / "commonroad" / "benchmark" / "set"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=real / "real" / "DEU_Muc-14_1_T-1.xml.gz",
                            config=planner_config(ScenarioConfig.from_overrides(
                                dynamics="kinematic")))
    if not sideslip:
        monkeypatch.setattr(SideslipEstimate, "__call__", lambda self, speed, lateral: 0.0)
    rows = []
    track = WaypointTracker.__call__

    def recorded(tracker, s, d, heading_err, speed):
        rows.append((env.plan.lane.curvature(s), d - env.plan.path.y_at(s)))
        return track(tracker, s, d, heading_err, speed)

    monkeypatch.setattr(WaypointTracker, "__call__", recorded)
    run_episode(env, 0, PdmPlanner())
    k, error = np.array([r for r in rows if abs(r[0]) > 0.03]).T
    cut = float(np.sum(error * k) / np.sum(k * k))  # m^2: the offset per unit curvature
    assert len(k) > 40
    assert (abs(cut) < 0.8) if sideslip else (cut > 1.5)  # measured: 0.46 and 2.01


def test_a_lane_reaches_past_the_end_of_a_lanelet_longer_than_its_reach():
    from hrl_mujoco.envs.commonroad.reader import read_scenario

    # CHN_Sha-12_1: lanelet 11 is 230 m long; its route goes on through 15 (10 m, a junction
    # turn) into 10. An ego near 11's end forecasts through the turn.
    real = Path(__file__).resolve().parents[2] / "results" / "commonroad" / "benchmark" / "set"
    network = read_scenario(real / "real" / "CHN_Sha-12_1_T-1.xml.gz").network
    assert network.length[11] > 200.0
    lane = network.lane_polyline(11)
    assert lane.length >= network.length[11] + network.length[15] + network.length[10] - 1.0
