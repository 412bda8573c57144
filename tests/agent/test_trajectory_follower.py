"""The trajectory follower (hrl_mujoco/agent/trajectory_follower.py) on committed scenario
files: recorded trajectories driven by the env's tracker through run_episode."""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from hrl_mujoco.agent.trajectory_follower import (
    POSITION_DEADBAND,
    Trajectory,
    TrajectoryFollower,
    tracking_errors,
)
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.commonroad_study import run_episode

SCENES = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
TUTORIAL = SCENES / "ZAM_Tutorial-1_1_T-1.xml"  # a straight road, the ego at 22 m/s
US101 = SCENES / "USA_US101-4_1_T-1.xml"  # a highway queue, the ego at 5.3 m/s, 10 s
# The stated tracking of a straight constant-speed trajectory on MuJoCo (measured: 0.0005 m,
# 0.43 m and 0.15 m/s on ZAM_Tutorial at 22 m/s).
STRAIGHT_LATERAL_M, STRAIGHT_ALONG_M, STRAIGHT_SPEED = 0.05, 1.0, 0.5


def _env(path: Path, dynamics: str = "mujoco") -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, config=ScenarioConfig.from_overrides(
            dynamics=dynamics))


def _straight(env: CommonRoadEnv, seconds: float, speed: float) -> Trajectory:
    """From the file's start along its yaw at ``speed`` for ``seconds``, at the file's steps."""
    st, dt = env.scenario.start, env.scenario.dt
    k = np.arange(round(seconds / dt) + 1)
    d = speed * k * dt
    rows = np.stack([k + st.time_step, st.x + d * math.cos(st.yaw), st.y + d * math.sin(st.yaw),
                     np.full(len(k), st.yaw), np.full(len(k), speed)], axis=1)
    return Trajectory.from_states(rows, dt, st.time_step)


def test_same_seed_same_episode():
    runs = []
    for _ in range(2):
        env = _env(TUTORIAL)
        trajectory = _straight(env, 4.0, env.scenario.start.speed)
        record = run_episode(env, 0, TrajectoryFollower(trajectory))
        runs.append((env.trajectory, record["termination"]))
    assert runs[0] == runs[1]


@pytest.mark.parametrize("dynamics", ["mujoco", "kinematic"])
def test_straight_constant_speed_is_tracked(dynamics):
    env = _env(TUTORIAL, dynamics)
    trajectory = _straight(env, 4.0, env.scenario.start.speed)
    record = run_episode(env, 0, TrajectoryFollower(trajectory))
    errors = tracking_errors(trajectory, env.driven, env.scenario.dt,
                             env.scenario.start.time_step)
    assert record["termination"] == "goal"
    assert errors["shared_steps"] == len(env.driven) > 10
    assert errors["max_lateral_m"] < STRAIGHT_LATERAL_M
    assert abs(errors["max_along_m"]) < STRAIGHT_ALONG_M
    assert abs(errors["max_speed_error"]) < STRAIGHT_SPEED


def test_a_lateral_offset_is_closed():
    """A trajectory 1 m to the left of the start: the car moves onto it."""
    env = _env(TUTORIAL)
    st = env.scenario.start
    straight = _straight(env, 4.0, st.speed)
    shift = (-math.sin(st.yaw), math.cos(st.yaw))
    trajectory = dataclasses.replace(straight, x=straight.x + shift[0], y=straight.y + shift[1])
    run_episode(env, 0, TrajectoryFollower(trajectory))
    errors = tracking_errors(trajectory, env.driven, env.scenario.dt, st.time_step)
    assert errors["max_lateral_m"] == pytest.approx(1.0, abs=0.01)  # at the start
    _, d = trajectory.path().project(env.driven[-1].x, env.driven[-1].y)
    assert abs(d) < 0.1


def test_a_trajectory_shorter_than_the_episode_brakes_to_rest():
    env = _env(US101)
    trajectory = _straight(env, 1.0, env.scenario.start.speed)
    record = run_episode(env, 0, TrajectoryFollower(trajectory))
    rows = np.array(env.trajectory)
    after = rows[rows[:, 0] > trajectory.end_time]
    assert record["time_s"] > trajectory.end_time + 1.0
    assert after[:, 4].min() < 0.2  # at rest before the episode ends
    assert record["termination"] in ("timeout", "collision")
    assert not record["at_fault"]  # a car that stands is struck, it strikes nobody


@pytest.mark.parametrize("dynamics", ["mujoco", "single_track", "kinematic"])
def test_a_standstill_trajectory_holds_a_car_at_rest(dynamics):
    env = _env(US101, dynamics)
    sc = env.scenarios[0]
    sc.start = dataclasses.replace(sc.start, speed=0.0)
    trajectory = _straight(env, 0.0, 0.0)  # one state: the start
    record = run_episode(env, 0, TrajectoryFollower(trajectory))
    rows = np.array(env.trajectory)
    before = rows[rows[:, 0] < record["time_s"] - 0.1]  # up to the ending's period
    assert len(before) > 10
    drift = np.hypot(before[:, 1] - rows[0, 1], before[:, 2] - rows[0, 2])
    assert drift.max() < 0.01
    assert before[:, 4].max() < 0.05


def test_schedule_and_target_speed():
    rows = [[0, 0.0, 0.0, 0.0, 10.0], [10, 10.0, 0.0, 0.0, 10.0]]
    follower = TrajectoryFollower(Trajectory.from_states(rows, 0.1))
    s0, v0 = follower.scheduled(0.0)
    s_end, v_end = follower.scheduled(1.0)
    assert s_end - s0 == pytest.approx(10.0)
    assert (v0, v_end) == (10.0, 10.0)
    assert follower.scheduled(5.0) == (pytest.approx(s_end), 0.0)  # held past the end
    assert follower.target_speed(0.0, s0) == 10.0  # on schedule
    assert follower.target_speed(0.0, s0 + POSITION_DEADBAND) == 10.0  # inside the deadband
    assert follower.target_speed(0.0, s0 - 5.0) > 10.0  # behind: faster
    assert follower.target_speed(5.0, s_end + 5.0) == 0.0  # past the held state: never < 0


def test_bad_trajectories_are_refused():
    with pytest.raises(ValueError, match="at least one state"):
        Trajectory.from_states([], 0.1)
    with pytest.raises(ValueError, match="must increase"):
        Trajectory.from_states([[1, 0, 0, 0, 1], [1, 1, 0, 0, 1]], 0.1)


def test_a_step_ends_at_the_episode_horizon():
    env = _env(TUTORIAL)
    env.reset(seed=0)
    follower = TrajectoryFollower(_straight(env, 4.0, env.scenario.start.speed))
    assert follower(env).time_bound == 0.5
    env.physics.step(round((env.scenario.time_limit - 0.2) / env.config.vehicle.physics_dt))
    assert follower(env).time_bound == pytest.approx(0.2, abs=1e-6)
