"""Physics and sensing conditions: friction, mass, actuator delay, observation dropout."""

import mujoco
import numpy as np
import pytest

from hrl_mujoco.env import LaneChangeEnv


def full_brake_decel(**conditions) -> float:
    """Mean deceleration [m/s^2] of a full brake from 5 m/s over 0.5 s, at the centre of mass
    (the chassis origin pitches under braking)."""
    env = LaneChangeEnv(ego_start_speed=5.0, obstacle_distance_min=59.0,
                        obstacle_distance_max=59.0, **conditions)
    env.reset(seed=0)
    phys = env.physics
    m, d, root = phys.model, phys.data, phys.model.body("ego/").id

    def speed() -> float:
        mujoco.mj_subtreeVel(m, d)
        return float(d.subtree_linvel[root][0])

    v0 = speed()
    for _ in range(10):
        phys.set_ego_controls(0.0, 0.0, 1.0)
        phys.step(10)
    return (v0 - speed()) / 0.5


def test_low_friction_caps_braking_at_mu_g():
    dry, icy = full_brake_decel(), full_brake_decel(tyre_friction=0.3)
    assert dry > 5.0  # the brake, not the road, limits on dry asphalt
    # The Coulomb limit: the road's friction force is at most mu times the car's weight.
    assert icy <= 0.3 * 9.81


def test_heavier_car_brakes_less_with_the_same_torque():
    assert full_brake_decel(ego_mass_scale=2.0) < 0.75 * full_brake_decel()


def test_actuator_delay_shifts_the_response_by_the_delay():
    speeds = {}
    for delay in (0.0, 0.2):
        env = LaneChangeEnv(actuator_delay=delay)
        env.record_trace = True
        env.reset(seed=0)
        _, _, _, _, info = env.step((0, 0))
        speeds[delay] = np.array([row[4] for row in info["trace"]])
    late, prompt = speeds[0.2], speeds[0.0]
    assert np.abs(late[:4]).max() < 1e-3  # nothing arrives in the first 0.2 s
    # Then the delayed car starts as the prompt one did 4 periods earlier (later the loop, which
    # saw a growing error during the delay, pushes harder).
    assert np.abs(late[4:12] - prompt[:8]).max() < 0.01


def test_observation_dropout_repeats_the_last_observation():
    env = LaneChangeEnv(obs_dropout=0.9)
    obs, _ = env.reset(seed=0)
    repeats = 0
    for _ in range(10):
        new, _, terminated, truncated, _ = env.step((0, 2))  # wait: 1 s, traffic moves on
        repeats += np.array_equal(new, obs)
        obs = new
        if terminated or truncated:
            break
    assert repeats >= 5


def test_conditions_change_between_episodes_and_are_validated():
    env = LaneChangeEnv()
    env.set_conditions(tyre_friction=0.5)
    assert env.physics.model.geom_friction[env.physics.model.geom("ground").id, 0] == 0.5
    with pytest.raises(ValueError, match="tyre_friction"):
        env.set_conditions(tyre_friction=5.0)
    with pytest.raises(ValueError, match="not a condition field"):
        env.set_conditions(lane_width=3.0)


def test_randomized_training_draws_conditions_per_episode_reproducibly():
    from hrl_mujoco.training import episode_conditions, parse_randomize

    ranges = parse_randomize(["tyre_friction=0.4:1.0", "ego_mass_scale=0.8:1.2"])
    draws = [episode_conditions(ranges, seed=3, episode=k) for k in range(50)]
    assert draws == [episode_conditions(ranges, seed=3, episode=k) for k in range(50)]
    frictions = [d["tyre_friction"] for d in draws]
    assert 0.4 <= min(frictions) < 0.5 and 0.9 < max(frictions) <= 1.0
    assert episode_conditions({}, 3, 0) == {}
    for bad in (["tyre_friction=1"], ["grip=0:1"], ["tyre_friction=1:0.5"],
                ["actuator_delay=0:0.1"]):
        with pytest.raises(ValueError):
            parse_randomize(bad)
