"""Evaluation and bench of CommonRoad scenario files (hrl_mujoco/envs/commonroad/env.py) with
the rule policy for them (hrl_mujoco/agent/commonroad_rule.py).

``evaluate_scenarios`` gives the rates over seeded episodes and ``per_episode``: one record per
episode with ``scenario_id``, ``termination`` (``goal`` at the goal region), ``start_x``,
``start_y``, ``start_speed`` (the ego's state at the first step, in the file's coordinates),
``min_ttc_s`` and ``min_thw_s`` (None where no leader was met), ``time_s`` and ``rms_jerk``.
"""

from __future__ import annotations

import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.commonroad.reader import read_scenario, scenario_files
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.sim.road_network import NetworkPhysics, NetworkSceneSpec
from hrl_mujoco.studies.commonroad_solution import (
    feasibility_checker,
    feasibility_summary,
    score_episode,
)

TERMINATIONS = ("goal", "collision", "off_road", "loss_of_control", "physics", "timeout")


def run_episode(env: CommonRoadEnv, seed: int) -> dict[str, Any]:
    """One episode of the rule; its record (CommonRoadEnv.episode_record) and step count."""
    env.reset(seed=seed)
    steps = 0
    while True:
        _, _, terminated, truncated, _ = env.step(commonroad_rule(env))
        steps += 1
        if terminated or truncated:
            break
    record = env.episode_record()
    record["steps"] = steps
    return record


def evaluate_scenarios(scenario: str | Path | list, episodes: int, seed: int,
                       config: ScenarioConfig, progress: bool = True,
                       solutions: str | Path | None = None) -> dict[str, Any]:
    """The rule on scenario files: episode k uses seed ``seed + k`` (which draws its file).
    Each episode's driven trajectory is checked for CommonRoad's KS and ST models where
    commonroad_dc imports, and written as a solution file into ``solutions`` when given
    (hrl_mujoco/studies/commonroad_solution.py)."""
    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    env = CommonRoadEnv(scenario=scenario, config=config)
    modules, why_not = feasibility_checker()
    start = time.perf_counter()
    records = []
    for k in tqdm(range(episodes), desc="commonroad-rule", unit="ep", disable=not progress,
                  dynamic_ncols=True):
        records.append(run_episode(env, seed + k))
        records[-1].update(score_episode(env, k, seed + k, solutions, modules))
    wall = time.perf_counter() - start
    counts = Counter(r["termination"] for r in records)
    n = len(records)
    return {"method": "commonroad-rule", "episodes": n,
            "goal_rate": 100.0 * counts["goal"] / n,
            "collision_rate": 100.0 * counts["collision"] / n,
            "off_road_rate": 100.0 * counts["off_road"] / n,
            "loss_of_control_rate": 100.0 * counts["loss_of_control"] / n,
            "terminations": {t: counts[t] for t in TERMINATIONS},
            "mean_episode_seconds": sum(r["time_s"] for r in records) / n,
            "wall_seconds": wall, "seed": seed,
            "scenario_files": [str(p) for p in env.files],
            "vehicle": config.vehicle.name, "gains_file": env.gains_file,
            "feasibility": ({"available": False, "reason": why_not} if modules is None else
                            {"available": True, **feasibility_summary(records)}),
            "per_episode": records}


def bench_scenarios(scenario: str | Path | list, config: ScenarioConfig,
                    episodes: int = 1) -> dict[str, Any]:
    """Per file: the seconds to read it and to build its MuJoCo scene, and the real-time factor
    (simulated over wall seconds, this process) of ``episodes`` rule episodes."""
    out = []
    for path in scenario_files(scenario):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            sc = read_scenario(path)
            t1 = time.perf_counter()
            phys = NetworkPhysics(NetworkSceneSpec(sc.lanelets, sc.obstacle_geometry(),
                                            config.vehicle.physics_dt,
                                            config.vehicle_params.car_spec()),
                           config.vehicle_params, config.control.control_period)
            t2 = time.perf_counter()
            env = CommonRoadEnv(scenario=path, config=config)
        raw = raw_step_factor(phys, env._replay_for(0), sc.start)
        sim = wall = 0.0
        for k in range(episodes):
            t = time.perf_counter()
            record = run_episode(env, k)
            wall += time.perf_counter() - t
            sim += record["time_s"]
        out.append({"scenario_id": sc.scenario_id, "obstacles": len(sc.obstacles),
                    "read_seconds": t1 - t0, "build_seconds": t2 - t1,
                    "sim_seconds": sim, "wall_seconds": wall,
                    "realtime_factor": sim / wall if wall > 0 else None,
                    "raw_mj_step_realtime_factor": raw})
    return {"scenarios": out}


def raw_step_factor(phys: NetworkPhysics, replay, start, seconds: float = 2.0) -> float:
    """Simulated over wall seconds of the bare scene: ``mj_step`` alone from the start state,
    the obstacles where they are at the start, no controller, no replay writes."""
    import mujoco

    phys.reset(start.x, start.y, start.yaw, start.speed, start.yaw_rate, replay)
    n = round(seconds / phys.model.opt.timestep)
    t = time.perf_counter()
    mujoco.mj_step(phys.model, phys.data, nstep=n)
    return seconds / (time.perf_counter() - t)


def render_scenarios(out: str | Path, scenario: str | Path | list, config: ScenarioConfig, *,
                     camera: str = "chase", width: int = 640, height: int = 480, seed: int = 0,
                     episodes: int = 1) -> dict[str, Any]:
    """The rule's episodes (seeds ``seed`` ...) rendered one after the other into ``out``
    (MP4, one frame per control period)."""
    from hrl_mujoco.base.errors import UserError
    from hrl_mujoco.base.files import write_atomic
    from hrl_mujoco.envs.rendering import RenderError, select_backend
    from hrl_mujoco.eval.video import VideoError, encode_mp4, find_ffmpeg

    try:
        backend = select_backend()
        find_ffmpeg()
    except (RenderError, VideoError) as exc:
        raise UserError(str(exc)) from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=scenario, config=config, render_mode="rgb_array_list",
                            camera=camera, width=width, height=height)
    frames, summary = [], []
    for k in range(episodes):
        record = run_episode(env, seed + k)
        frames.extend(env.render())
        summary.append({"seed": seed + k, **{key: record[key] for key in
                                             ("scenario_id", "termination", "time_s")}})
    env.close()
    fps = env.metadata["render_fps"]
    write_atomic(Path(out), lambda tmp: encode_mp4(tmp, frames, fps))
    return {"video": str(out), "frames": len(frames), "fps": fps, "backend": backend,
            "episodes": summary}
