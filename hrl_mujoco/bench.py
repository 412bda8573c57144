"""``hrl-mujoco bench``: simulated seconds per wall second, ours against bare MuJoCo and highway-env.

A benchmark, not a test: it measures and prints. Everything runs in this one process on one core
(MuJoCo and the env are single-threaded; highway-env is pure Python).
"""

from __future__ import annotations

import time
from typing import Any

import mujoco

from hrl_mujoco.env import LaneChangeEnv
from hrl_mujoco.policies import SlotPolicy


def env_realtime_factor(episodes: int, seed: int = 0) -> tuple[float, list[float]]:
    """(realtime factor, simulated seconds per episode) of the env driven by the slot policy."""
    env = LaneChangeEnv()
    policy = SlotPolicy(env.config)
    seconds = []
    start = time.perf_counter()
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        seconds.append(info["sim_time"])
    return sum(seconds) / (time.perf_counter() - start), seconds


def raw_mj_step_realtime_factor(episode_seconds: list[float], seed: int = 0) -> float:
    """The same model stepped bare: per episode, the same reset, then mj_step for as long as the
    env episode lasted, with fixed controls (ego held on the brake, traffic at its start speed).
    The physics load is the same (four tyre contacts, three moving cars); no Python runs between
    steps."""
    env = LaneChangeEnv()
    phys = env.physics
    wall = 0.0
    for ep, seconds in enumerate(episode_seconds):
        env.reset(seed=seed + ep)
        phys.set_ego_controls(0.0, 0.0, 1.0)
        for i in range(3):
            phys.set_traffic_speed(i, phys.traffic_speed(i))
        nstep = round(seconds / env.config.physics_dt)
        start = time.perf_counter()
        mujoco.mj_step(phys.model, phys.data, nstep=nstep)
        wall += time.perf_counter() - start
    return sum(episode_seconds) / wall


def highway_env_realtime_factor(episodes: int) -> float | None:
    """highway-env in a matched set-up: 2 lanes, 3 other cars, 30 Hz simulation (None if absent)."""
    try:
        import gymnasium as gym
        import highway_env  # noqa: F401  (registers highway-v0)
    except ImportError:
        return None
    env = gym.make("highway-v0", config={
        "lanes_count": 2, "vehicles_count": 3, "simulation_frequency": 30,
        "policy_frequency": 1, "duration": 40, "offscreen_rendering": True})
    sim = 0.0
    start = time.perf_counter()
    for ep in range(episodes):
        env.reset(seed=ep)
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(1)  # IDLE
            done = terminated or truncated
            sim += 1.0 / env.unwrapped.config["policy_frequency"]
    env.close()
    return sim / (time.perf_counter() - start)


def run_bench(episodes: int = 20) -> dict[str, Any]:
    env_rtf, seconds = env_realtime_factor(episodes)
    raw = raw_mj_step_realtime_factor(seconds)
    highway = highway_env_realtime_factor(max(2, episodes // 4))
    return {
        "realtime_factor": env_rtf,
        "raw_mj_step_realtime_factor": raw,
        "highway_env_realtime_factor": highway,
        "env_over_raw": env_rtf / raw,
        "env_over_highway_env": env_rtf / highway if highway else None,
        "episodes": episodes,
        "simulated_seconds": sum(seconds),
    }
