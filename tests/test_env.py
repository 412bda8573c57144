"""The environment: gymnasium contract, determinism, events from the physics, bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hrl_mujoco  # noqa: F401  (registers the ids)
from hrl_mujoco.config import OPTION_REWARD_TERMS, PLANNER_REWARD_TERMS
from hrl_mujoco.env import LaneChangeEnv, LaneChangeFlatEnv
from hrl_mujoco.policies import SlotPolicy


@pytest.mark.parametrize("env_id", ["hrl_mujoco/LaneChange-v0", "hrl_mujoco/LaneChangeFlat-v0"])
def test_gymnasium_checker_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (14,)


def test_action_spaces():
    assert gym.make("hrl_mujoco/LaneChange-v0").action_space == gym.spaces.MultiDiscrete([2, 3])
    assert gym.make("hrl_mujoco/LaneChangeFlat-v0").action_space == gym.spaces.Discrete(6)


def run(env, seed, actions=None):
    policy = SlotPolicy(env.config)
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        observations.append(obs)
        rewards.append(r)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), info


def test_same_seed_same_episode_other_seed_other_episode():
    env = LaneChangeEnv(noise_std=0.1)
    o1, r1, _ = run(env, 7)
    o2, r2, _ = run(LaneChangeEnv(noise_std=0.1), 7)
    o3, _, _ = run(env, 8)
    assert o1.shape == o2.shape and np.array_equal(o1, o2) and np.array_equal(r1, r2)
    assert o1.shape != o3.shape or not np.array_equal(o1, o3)


def test_info_carries_named_reward_terms_that_sum_to_the_reward():
    env = LaneChangeEnv()
    env.reset(seed=0)
    _, reward, _, _, info = env.step((0, 0))
    assert tuple(info["reward_terms_option"]) == OPTION_REWARD_TERMS
    assert tuple(info["reward_terms_planner"]) == PLANNER_REWARD_TERMS
    assert info["reward_option"] == pytest.approx(sum(info["reward_terms_option"].values()))
    assert reward == pytest.approx(info["reward_option"] + info["reward_planner"])
    for key in ("collision", "lane_invasion", "success"):
        assert isinstance(info[key], bool)
    assert info["termination"] is None


def test_flat_action_maps_to_option_and_choice():
    env = LaneChangeFlatEnv()
    env.reset(seed=0)
    _, _, _, _, info = env.step(5)
    assert (info["option"], info["choice"]) == (1, 2)


def test_driving_into_the_parked_car_is_a_collision_from_the_contact():
    # collision_gap 0: only a MuJoCo contact can report it.
    env = LaneChangeEnv(collision_gap=0.0, obstacle_distance_min=30.0, obstacle_distance_max=30.0)
    env.reset(seed=0)
    for _ in range(10):
        _, _, terminated, _, info = env.step((0, 0))  # keep following the lane, fast
        if terminated:
            break
    assert info["collision"] and info["termination"] == "collision"
    assert info["reward_terms_option"]["collision"] == -100.0
    assert env.physics.ego_car_contact()


def test_forcing_the_ego_over_the_lane_line_while_following_is_a_lane_invasion():
    env = LaneChangeEnv(obstacle_distance_min=59.0, obstacle_distance_max=59.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step((0, 0))
    assert not info["lane_invasion"]
    chassis = env.physics.model.body("ego/chassis").id
    env.physics.data.xfrc_applied[chassis, 1] = -20000.0  # N, beyond tyre grip (15 kN)
    _, _, _, _, info = env.step((0, 1))
    assert info["lane_invasion"]


def test_a_lane_change_itself_is_not_a_lane_invasion():
    env = LaneChangeEnv(obstacle_distance_min=59.0, obstacle_distance_max=59.0,
                        car_a_offset=-40.0)
    env.reset(seed=0)
    env.step((0, 0))
    _, _, _, _, info = env.step((1, 1))
    assert not info["lane_invasion"] and not info["collision"]
    assert abs(info["ego_y"] - 3.5) < 0.3


def test_physics_divergence_ends_the_episode_with_a_reason():
    env = LaneChangeEnv()
    env.reset(seed=0)
    env.physics.data.qvel[:] = np.nan
    obs, _, terminated, _, info = env.step((0, 0))
    assert terminated and info["termination"] == "physics"
    assert np.isfinite(obs).all()


def test_noise_changes_the_observation_but_not_the_physics():
    clean, _ = LaneChangeEnv().reset(seed=3)
    noisy, _ = LaneChangeEnv(noise_std=0.1).reset(seed=3)
    assert not np.array_equal(clean, noisy)
    assert np.abs(clean - noisy).max() < 10.0


@pytest.mark.parametrize("overrides, fragment", [
    ({"no_such_field": 1}, "unknown scenario field 'no_such_field'"),
    ({"traffic_speed_min": -1.0}, "'traffic_speed_min'"),
    ({"obstacle_distance_max": 500.0}, "'obstacle_distance_max'"),
    ({"control_period": 0.0525}, "whole number of physics steps"),
    ({"lane_width": "wide"}, "'lane_width' must be a number"),
    ({"control": "mpc"}, "'control'"),
])
def test_invalid_scenario_fields_raise_value_error_naming_them(overrides, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(")):
        gym.make("hrl_mujoco/LaneChange-v0", **overrides)


def test_direct_control_runs_without_pid():
    env = LaneChangeEnv(control="direct")
    env.reset(seed=0)
    _, _, _, _, info = env.step((0, 0))
    assert info["step_duration"] == pytest.approx(0.5)
    assert info["ego_speed"] > 0.3
