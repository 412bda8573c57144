"""CommonRoad's ST and KS models on scenario files (hrl_mujoco/sim/network_reduced.py): the
start state, the replay, the speed profile against MuJoCo's, collisions by footprint, drawing,
and the bench."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hrl_mujoco  # noqa: F401  (registers the envs)
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.sim.network_reduced import NetworkReducedPhysics
from hrl_mujoco.sim.road_network import NetworkPhysics
from hrl_mujoco.studies.commonroad_study import bench_scenarios, run_episode

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
HIGHWAY = SET / "USA_US101-3_3_T-1.xml"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"
MODELS = ("mujoco", "single_track", "kinematic")


def _env(path, dynamics: str) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, dynamics=dynamics)


def test_gym_make_takes_the_model_and_the_physics_follows_it():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for dynamics, kind in (("mujoco", NetworkPhysics), ("single_track", NetworkReducedPhysics),
                               ("kinematic", NetworkReducedPhysics)):
            env = gym.make("hrl_mujoco/CommonRoad-v0", scenario=str(SIMPLE), dynamics=dynamics)
            env.reset(seed=0)
            assert type(env.unwrapped.physics) is kind
            assert env.unwrapped.config.vehicle.dynamics == dynamics
    assert NetworkReducedPhysics(env.unwrapped.physics.spec, dynamics="kinematic").kinematic
    with pytest.raises(ValueError, match="single_track"):
        NetworkReducedPhysics(env.unwrapped.physics.spec, dynamics="mujoco")


def test_the_three_models_start_at_the_planning_problems_state():
    from commonroad.common.reader.file_reader_xml import XMLFileReader

    _, problems = XMLFileReader(str(HIGHWAY)).open()
    init = next(iter(problems.planning_problem_dict.values())).initial_state
    for dynamics in MODELS:
        env = _env(HIGHWAY, dynamics)
        env.reset(seed=0)
        ego = env.physics.ego()
        assert ego.x == pytest.approx(float(init.position[0]), abs=1e-9)
        assert ego.y == pytest.approx(float(init.position[1]), abs=1e-9)
        assert ego.yaw == pytest.approx(float(init.orientation), abs=1e-9)
        assert ego.speed == pytest.approx(float(init.velocity), abs=1e-6)
        assert ego.speed == pytest.approx(9.65, abs=1e-6)
        assert env.physics.time == 0.0 and env.time_step() == env.scenario.start.time_step


def test_reduced_models_replay_the_obstacles_as_the_mujoco_scene_does():
    mj, st = _env(HIGHWAY, "mujoco"), _env(HIGHWAY, "single_track")
    mj.reset(seed=0)
    st.reset(seed=0)
    for _ in range(3):
        for env in (mj, st):
            env.physics.set_ego_controls(0.0, 0.0, 0.0)
            env.physics.step(200)  # 1 s, ten of the file's time steps
        assert st.physics.step_index == mj.physics.step_index
        for k in range(len(mj.scenario.obstacles)):
            if mj.physics.replay.present[mj.physics.step_index, k]:
                assert st.physics.obstacle_pose(k) == pytest.approx(mj.physics.obstacle_pose(k),
                                                                    abs=1e-9)


def test_single_tracks_straight_line_speed_profile_is_mujocos_within_stated_tolerances():
    # The rule on the tutorial's straight road (22 m/s, goal at 3.5 s): ST's speed within
    # 0.3 m/s and its position within 0.6 m of MuJoCo's at every control period (measured:
    # 0.246 m/s, 0.491 m); KS drives the same as ST on a straight line.
    traces = {}
    for dynamics in MODELS:
        env = _env(SIMPLE, dynamics)
        record = run_episode(env, 0)
        assert record["termination"] == "goal"
        traces[dynamics] = np.array(env.trajectory)
    mj, st, ks = traces["mujoco"], traces["single_track"], traces["kinematic"]
    assert len(mj) == len(st) == len(ks) == 71  # 3.5 s at 20 Hz, and the start
    assert np.abs(st[:, 4] - mj[:, 4]).max() < 0.3
    assert np.abs(st[:, 1] - mj[:, 1]).max() < 0.6
    assert np.abs(st[:, 2] - mj[:, 2]).max() < 1e-6  # no steering on the centre line
    assert np.abs(st[:, 1:] - ks[:, 1:]).max() < 1e-9
    # Open loop, 1 s at throttle 0.4, 1 s coasting, 1 s at brake 0.3: within 0.75 m/s
    # (measured 0.676: ST loses less speed coasting than the MuJoCo car).
    speeds = {}
    for dynamics in ("mujoco", "single_track"):
        env = _env(SIMPLE, dynamics)
        env.reset(seed=0)
        out = []
        for k in range(60):
            env.physics.set_ego_controls(0.0, 0.4 if k < 20 else 0.0, 0.3 if k >= 40 else 0.0)
            env.physics.step(10)
            out.append(env.physics.ego().speed)
        speeds[dynamics] = np.array(out)
    gap = np.abs(speeds["single_track"] - speeds["mujoco"])
    assert 0.5 < gap.max() < 0.75


def test_a_recorded_car_running_into_the_ego_is_a_footprint_overlap_on_the_reduced_models(
        tmp_path):
    # As tests/envs/test_commonroad.py's MuJoCo-contact test: the ego at 5 m/s instead of 22.
    text = SIMPLE.read_text()
    old = "<exact>22.0</exact>\n      </velocity>\n      <yawRate>"
    assert old in text
    path = tmp_path / "slow.xml"
    path.write_text(text.replace(old, "<exact>5.0</exact>\n      </velocity>\n      <yawRate>"))
    ends = {}
    for dynamics in MODELS:
        env = _env(path, dynamics)
        env.reset(seed=0)
        while True:
            _, _, terminated, truncated, info = env.step((0, 2))
            if terminated or truncated:
                break
        assert info["termination"] == "collision"
        assert env.physics.ego_obstacle_contact() == 0
        ends[dynamics] = env.physics.time
    # Footprints are checked every control period, MuJoCo's contacts every physics step.
    assert abs(ends["single_track"] - ends["mujoco"]) <= 0.5
    assert ends["single_track"] == pytest.approx(ends["kinematic"], abs=0.05)


def test_footprint_overlap_with_a_rotated_obstacle():
    env = _env(SIMPLE, "single_track")
    env.reset(seed=0)
    phys = env.physics
    r = phys.replay
    k = phys.step_index
    ox, oy = float(r.x[k, 0]), float(r.y[k, 0])
    half_l, half_w = phys.ego_half_extents
    length, width = env.scenario.obstacles[0].length, env.scenario.obstacles[0].width
    r.yaw[k, 0] = math.pi / 2  # the obstacle across the road: its length along y
    for dy, touching in ((0.5 * length + half_w - 0.05, True), (0.5 * length + half_w + 0.05, False)):
        phys._x[0], phys._x[1], phys._x[4] = ox, oy + dy, 0.0
        assert (phys.ego_obstacle_contact() == 0) is touching
    for dx, touching in ((0.5 * width + half_l - 0.05, True), (0.5 * width + half_l + 0.05, False)):
        phys._x[0], phys._x[1] = ox + dx, oy
        assert (phys.ego_obstacle_contact() == 0) is touching


def test_a_reduced_model_draws_its_state_into_the_files_scene():
    env = _env(HIGHWAY, "single_track")
    env.reset(seed=0)
    env.physics.set_ego_controls(0.05, 0.2, 0.0)
    env.physics.step(400)  # 2 s: about 20 m from the start
    ego = env.physics.ego()
    data, model = env.physics.data, env.physics.model
    body = model.body("ego/").id
    assert data.xpos[body][:2] == pytest.approx([ego.x, ego.y], abs=1e-9)
    assert data.time == pytest.approx(env.physics.time)
    x, y, _ = env.physics.obstacle_pose(0)
    assert data.xpos[model.body("obstacle_0").id][:2] == pytest.approx([x, y], abs=1e-9)
    # The cameras on the car follow it (chase: behind and above the ego, turning with it).
    chase = data.cam_xpos[model.camera("ego/chase").id]
    behind = (ego.x - chase[0]) * math.cos(ego.yaw) + (ego.y - chase[1]) * math.sin(ego.yaw)
    assert 2.0 < behind < 15.0 and math.hypot(ego.x - chase[0], ego.y - chase[1]) < 15.0


def test_bench_gives_each_models_figures_and_the_reduced_bare_step_is_faster():
    out = {}
    for dynamics in MODELS:
        cfg = ScenarioConfig.from_overrides(dynamics=dynamics)
        figures = bench_scenarios([str(SIMPLE)], cfg, episodes=1)
        row = figures["scenarios"][0]
        assert figures["dynamics"] == dynamics
        assert row["sim_seconds"] == pytest.approx(3.5, abs=1e-6)
        out[dynamics] = row
    for dynamics in ("single_track", "kinematic"):
        # The bare model: 2 s in control periods. Measured ratios to MuJoCo's mj_step far
        # above 3 on an idle machine (docs/commonroad.md); 2.8 on a machine running three
        # other jobs, so this asks only for faster by half (speed figures are benchmarks').
        assert (out[dynamics]["raw_step_realtime_factor"]
                > 1.5 * out["mujoco"]["raw_step_realtime_factor"])


def test_the_cameras_clip_near_the_car_on_a_kilometre_wide_file():
    # MuJoCo's clipping planes scale with the statistic extent (znear 0.01 of it): computed
    # from DEU_A9-3_1's ground plane it was 7061 m, a near plane 70 m ahead of the camera.
    env = _env(SET / "DEU_A9-3_1_T-1.xml", "mujoco")
    m = env.physics.model
    assert m.stat.extent == 100.0
    assert m.vis.map.znear * m.stat.extent == pytest.approx(1.0, rel=1e-6)
    assert m.vis.map.zfar * m.stat.extent >= 2.0 * 2289.0  # the road is 2289 m across in x
