"""``hrl-mujoco bench``: simulated seconds per wall second, ours against bare MuJoCo and
highway-env, the env on each rung of the fidelity ladder (MuJoCo, CommonRoad ST, KS), and the
env with the MPC tracker (its solve times too), and the env with the friction-peak tyre and all
three driver assists against the Coulomb tyre without them (TYRES_ASSISTS: what they cost per
control period).

A benchmark, not a test: it measures and prints. Everything runs in this one process on one core
(MuJoCo and the env are single-threaded; highway-env is pure Python). The machines are shared
and noisy, so the measurements are interleaved in rounds and the ratios are the medians of the
per-round ratios: a slow patch of the machine then hits them all alike. Solve times are given
in wall time and in the thread's CPU time (on a shared machine the wall time also holds the
time other processes had the core).
"""

from __future__ import annotations

import statistics
import time
from importlib.metadata import version
from typing import Any

import mujoco

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.eval.metrics import percentile_figures


def env_episodes(env: LaneChangeEnv, seeds: list[int]) -> tuple[float, list[float]]:
    """(wall seconds, simulated seconds per episode) of the env driven by the slot policy."""
    start = time.perf_counter()
    seconds = [episode.sim_seconds for episode in rollout(env, SlotPolicy(env.config), seeds)]
    return time.perf_counter() - start, seconds


def mpc_episodes(env: LaneChangeEnv, seeds: list[int]
                 ) -> tuple[float, float, list[float], list[float], int]:
    """(wall seconds, simulated seconds, solve times [ms] in wall and CPU time, fallbacks) of
    the env with controller='mpc' driven by the slot policy."""
    start = time.perf_counter()
    episodes = list(rollout(env, SlotPolicy(env.config), seeds))
    wall = time.perf_counter() - start
    return (wall, sum(e.sim_seconds for e in episodes),
            [t for e in episodes for t in e.mpc_solve_ms],
            [t for e in episodes for t in e.mpc_solve_cpu_ms],
            sum(e.mpc_fallbacks for e in episodes))


def raw_episodes(env: LaneChangeEnv, seeds: list[int], seconds: list[float]) -> float:
    """Wall seconds of the same model stepped bare: per episode the same reset, then mj_step for
    as long as the env episode lasted, with fixed controls (ego held on the brake, traffic at its
    start speed) and the running gear written once. Same physics load (four tyre contacts,
    three moving cars), no Python between steps."""
    phys = env.physics
    wall = 0.0
    for seed, duration in zip(seeds, seconds):
        env.reset(seed=seed)
        phys.chassis.update(0.0, 0.0, 1.0)
        for i in range(3):
            phys.set_traffic_speed(i, phys.traffic_speed(i))
        nstep = round(duration / env.config.vehicle.physics_dt)
        start = time.perf_counter()
        mujoco.mj_step(phys.model, phys.data, nstep=nstep)
        wall += time.perf_counter() - start
    return wall


def make_highway_env():
    """highway-env in a matched set-up: 2 lanes, 3 other cars, 30 Hz simulation (None if absent)."""
    try:
        import gymnasium as gym
        import highway_env  # noqa: F401  (registers highway-v0)
    except ImportError:
        return None
    return gym.make("highway-v0", config={
        "lanes_count": 2, "vehicles_count": 3, "simulation_frequency": 30,
        "policy_frequency": 1, "duration": 40, "offscreen_rendering": True})


def highway_episodes(env, seeds: list[int]) -> tuple[float, float]:
    """(wall seconds, simulated seconds) of highway-env episodes with the IDLE action."""
    sim = 0.0
    start = time.perf_counter()
    for seed in seeds:
        env.reset(seed=seed)
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(1)  # IDLE
            done = terminated or truncated
            sim += 1.0 / env.unwrapped.config["policy_frequency"]
    return time.perf_counter() - start, sim


def render_fps(width: int = 640, height: int = 480, frames: int = 200,
               config: ScenarioConfig | None = None) -> dict[str, float]:
    """Frames per second of the video renderer (scene update, markers, text, render), alone
    and one frame per control period of a running episode; shadows off (road.xml)."""
    from hrl_mujoco.envs.rendering import EpisodeRenderer

    env = LaneChangeEnv(config=config)
    obs, _ = env.reset(seed=0)
    renderer = EpisodeRenderer(env, "chase", width, height)
    env.step(SlotPolicy(env.config)(obs))
    renderer.frame()  # warm-up: first frame uploads the textures
    start = time.perf_counter()
    for _ in range(frames):
        renderer.frame()
    render_only = frames / (time.perf_counter() - start)
    start = time.perf_counter()
    episode = next(rollout(env, SlotPolicy(env.config), [1], frame=renderer.frame))
    with_physics = len(episode.frames) / (time.perf_counter() - start)
    renderer.close()
    return {"render_fps": render_only, "render_fps_with_physics": with_physics,
            "render_size": f"{width}x{height}"}


REDUCED = ("single_track", "kinematic")  # the fidelity ladder's cheaper rungs
# The tyre model and the assists switched off and on, whatever the vehicle's own.
TYRES_ASSISTS = {
    "off": {"tyre_model": "coulomb", "abs": False, "traction_control": False,
            "stability_control": False},
    "on": {"tyre_model": "peak", "abs": True, "traction_control": True,
           "stability_control": True},
}


def run_bench(episodes: int = 20, rounds: int = 3,
              config: ScenarioConfig | None = None) -> dict[str, Any]:
    config = (config or ScenarioConfig()).replace(dynamics="mujoco")
    env = LaneChangeEnv(config=config)
    reduced = {name: LaneChangeEnv(config=config.replace(dynamics=name)) for name in REDUCED}
    # The same scenario with the MPC tracker (none under direct control: nothing to track).
    mpc = (LaneChangeEnv(config=config.replace(controller="mpc"))
           if config.control.mode == "pid" else None)
    highway = make_highway_env()
    assist_envs = {k: LaneChangeEnv(config=config.replace(**v)) for k, v in TYRES_ASSISTS.items()}
    assist_totals = {k: [0.0, 0.0] for k in TYRES_ASSISTS}  # wall, simulated seconds
    assist_ratios: list[float] = []
    assist_cost_us: list[float] = []  # per control period, on less off
    per_round = max(1, episodes // rounds)
    totals = {"env_wall": 0.0, "raw_wall": 0.0, "sim": 0.0, "hw_wall": 0.0, "hw_sim": 0.0,
              "mpc_wall": 0.0, "mpc_sim": 0.0, "mpc_fallbacks": 0}
    reduced_totals = {name: [0.0, 0.0] for name in REDUCED}  # wall, simulated seconds
    raw_ratios, hw_ratios, mpc_ratios = [], [], []
    reduced_ratios: dict[str, list[float]] = {name: [] for name in REDUCED}
    solve_ms: list[float] = []
    solve_cpu_ms: list[float] = []
    for r in range(rounds):
        seeds = list(range(r * per_round, (r + 1) * per_round))
        env_wall, seconds = env_episodes(env, seeds)
        raw_wall = raw_episodes(env, seeds, seconds)
        sim = sum(seconds)
        totals["env_wall"] += env_wall
        totals["raw_wall"] += raw_wall
        totals["sim"] += sim
        raw_ratios.append(raw_wall / env_wall)
        for name, other in reduced.items():  # the same seeds on each rung
            wall, other_seconds = env_episodes(other, seeds)
            reduced_totals[name][0] += wall
            reduced_totals[name][1] += sum(other_seconds)
            reduced_ratios[name].append((sum(other_seconds) / wall) / (sim / env_wall))
        if mpc is not None:
            mpc_wall, mpc_sim, wall_ms, cpu_ms, fallbacks = mpc_episodes(mpc, seeds)
            totals["mpc_wall"] += mpc_wall
            totals["mpc_sim"] += mpc_sim
            totals["mpc_fallbacks"] += fallbacks
            solve_ms += wall_ms
            solve_cpu_ms += cpu_ms
            mpc_ratios.append((mpc_sim / mpc_wall) / (sim / env_wall))
        factors, per_period = {}, {}
        for name, other in assist_envs.items():
            wall, other_seconds = env_episodes(other, seeds)
            assist_totals[name][0] += wall
            assist_totals[name][1] += sum(other_seconds)
            factors[name] = sum(other_seconds) / wall
            per_period[name] = wall / (sum(other_seconds) / config.control.control_period)
        assist_ratios.append(factors["on"] / factors["off"])
        assist_cost_us.append(1e6 * (per_period["on"] - per_period["off"]))
        if highway is not None:
            hw_wall, hw_sim = highway_episodes(highway, seeds[: max(1, len(seeds) // 3)])
            totals["hw_wall"] += hw_wall
            totals["hw_sim"] += hw_sim
            hw_ratios.append((sim / env_wall) / (hw_sim / hw_wall))
    return {
        "realtime_factor": totals["sim"] / totals["env_wall"],
        "raw_mj_step_realtime_factor": totals["sim"] / totals["raw_wall"],
        "highway_env_realtime_factor": (totals["hw_sim"] / totals["hw_wall"]
                                        if highway is not None else None),
        "env_over_raw": statistics.median(raw_ratios),
        "env_over_highway_env": statistics.median(hw_ratios) if hw_ratios else None,
        "highway_env_version": version("highway-env") if highway is not None else None,
        **{f"{name}_realtime_factor": sim / wall for name, (wall, sim) in reduced_totals.items()},
        **{f"{name}_over_mujoco": statistics.median(reduced_ratios[name]) for name in REDUCED},
        "episodes": per_round * rounds,
        "rounds": rounds,
        "simulated_seconds": totals["sim"],
        # The same episodes with controller='mpc' (null under direct control).
        "mpc_realtime_factor": (totals["mpc_sim"] / totals["mpc_wall"]
                                if mpc is not None else None),
        "mpc_over_pid": statistics.median(mpc_ratios) if mpc_ratios else None,
        **percentile_figures("mpc_solve_ms", solve_ms),
        **percentile_figures("mpc_solve_cpu_ms", solve_cpu_ms),
        "mpc_solves": len(solve_ms),
        "mpc_fallbacks": totals["mpc_fallbacks"] if mpc is not None else None,
        # The same episodes with the Coulomb tyre and no assists, and with the friction peak
        # and ABS, traction and stability control (TYRES_ASSISTS).
        **{f"tyres_assists_{name}_realtime_factor": sim / wall
           for name, (wall, sim) in assist_totals.items()},
        "tyres_assists_on_over_off": statistics.median(assist_ratios),
        "tyres_assists_cost_us_per_control_period": statistics.median(assist_cost_us),
    }
