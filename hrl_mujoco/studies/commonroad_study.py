"""Evaluation and bench of CommonRoad scenario files (hrl_mujoco/envs/commonroad/env.py) with
the rule policy for them (hrl_mujoco/agent/commonroad_rule.py) or a policy trained on them
(``train --scenario``; any observation -> (option, choice) callable with ``reset()``).

``evaluate_scenarios`` gives the rates over seeded episodes and ``per_episode``: one record per
episode with ``scenario_id``, ``termination`` (``goal`` at the goal region), ``start_x``,
``start_y``, ``start_speed`` (the ego's state at the first step, in the file's coordinates),
``min_ttc_s`` and ``min_thw_s`` (None where no leader was met), ``time_s``, ``rms_jerk``,
``controller`` and the lateral tracking figures (CommonRoadEnv's TrackingFigures); with the
MPC the rates gain its solves pooled over the episodes (``mpc_solve_ms_p50/p95/max``, wall
and CPU) and each record its solve and fallback counts.
"""

from __future__ import annotations

import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, read_scenario, scenario_files
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.sim.network_reduced import network_physics
from hrl_mujoco.sim.road_network import NetworkPhysics, NetworkSceneSpec
from hrl_mujoco.studies.commonroad_solution import (
    feasibility_checker,
    feasibility_summary,
    score_episode,
)

TERMINATIONS = ("goal", "collision", "off_road", "loss_of_control", "physics", "timeout")


def run_episode(env: CommonRoadEnv, seed: int, policy: Any = None) -> dict[str, Any]:
    """One episode of the rule (or of ``policy``); its record (CommonRoadEnv.episode_record)
    and step count."""
    obs, _ = env.reset(seed=seed)
    if policy is not None:
        policy.reset()
    steps = 0
    while True:
        if getattr(policy, "plans", False):  # a planner that gives the env's step (PlannedStep)
            obs, _, terminated, truncated, _ = env.drive(policy(env))
        else:
            if policy is None:
                action = commonroad_rule(env)
            else:  # a planner that reads the env (reads_env), or a policy of the observation
                action = policy(env) if getattr(policy, "reads_env", False) else policy(obs)
            obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            break
    record = env.episode_record()
    record["steps"] = steps
    return record


def evaluate_scenarios(scenario: str | Path | list, episodes: int, seed: int,
                       config: ScenarioConfig, progress: bool = True, policy: Any = None,
                       label: str = "commonroad-rule",
                       solutions: str | Path | None = None,
                       strict: bool = False) -> dict[str, Any]:
    """The rule (or ``policy``, named ``label``) on scenario files: episode k uses seed
    ``seed + k`` (which draws its file). Each episode's driven trajectory is checked for
    CommonRoad's KS and ST models where commonroad_dc imports, and written as a solution file
    into ``solutions`` when given (hrl_mujoco/studies/commonroad_solution.py). A file of a
    folder or list that cannot be used is skipped and listed in ``skipped`` ({file, reason});
    ``strict`` raises ScenarioFileError at the first instead."""
    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    env = CommonRoadEnv(scenario=scenario, config=config, strict=strict)
    modules, why_not = feasibility_checker()
    start = time.perf_counter()
    records = []
    for k in tqdm(range(episodes), desc=label, unit="ep", disable=not progress,
                  dynamic_ncols=True):
        records.append(run_episode(env, seed + k, policy))
        records[-1].update(score_episode(env, k, seed + k, solutions, modules))
    wall = time.perf_counter() - start
    solves = {key: [ms for r in records for ms in r.pop(key, [])]
              for key in ("mpc_solve_ms", "mpc_solve_cpu_ms")}
    counts = Counter(r["termination"] for r in records)
    n = len(records)
    return {"method": label, "episodes": n,
            "goal_rate": 100.0 * counts["goal"] / n,
            "collision_rate": 100.0 * counts["collision"] / n,
            "off_road_rate": 100.0 * counts["off_road"] / n,
            "loss_of_control_rate": 100.0 * counts["loss_of_control"] / n,
            "terminations": {t: counts[t] for t in TERMINATIONS},
            "mean_episode_seconds": sum(r["time_s"] for r in records) / n,
            "wall_seconds": wall, "seed": seed,
            "scenario_files": [str(p) for p in env.files],
            "skipped": [{"file": str(path), "reason": reason} for path, reason in env.skipped],
            "dynamics": config.vehicle.dynamics, "vehicle": config.vehicle.name,
            "gains_file": env.gains_file,
            "controller": config.control.controller, **tracking_summary(records, solves),
            "feasibility": ({"available": False, "reason": why_not} if modules is None else
                            {"available": True, **feasibility_summary(records)}),
            "per_episode": records}


def tracking_summary(records: list[dict[str, Any]], solves: dict[str, list[float]]
                     ) -> dict[str, Any]:
    """Over the episodes: the largest lateral tracking figures, the mean RMS jerk, and the
    MPC's solves (counts, and percentiles of the pooled solve times where there are any)."""
    def largest(key: str) -> float | None:
        values = [r[key] for r in records if r.get(key) is not None]
        return max(values) if values else None

    out: dict[str, Any] = {"peak_offset_follow_m": largest("peak_offset_follow_m"),
                           "peak_path_error_m": largest("peak_path_error_m"),
                           "mean_rms_jerk": sum(r["rms_jerk"] for r in records) / len(records)}
    if any("mpc_solves" in r for r in records):
        out["mpc_solves"] = sum(r.get("mpc_solves", 0) for r in records)
        out["mpc_fallbacks"] = sum(r.get("mpc_fallbacks", 0) for r in records)
        for key, values in solves.items():
            if values:
                p50, p95 = np.percentile(values, [50, 95])
                out.update({f"{key}_p50": float(p50), f"{key}_p95": float(p95),
                            f"{key}_max": max(values)})
    return out


def bench_scenarios(scenario: str | Path | list, config: ScenarioConfig,
                    episodes: int = 1) -> dict[str, Any]:
    """Per file: the seconds to read it and to build its MuJoCo scene, and the real-time factor
    (simulated over wall seconds, this process) of ``episodes`` rule episodes. A file that
    cannot be used is listed in ``skipped`` ({file, reason}) and the rest are timed."""
    out, skipped = [], []
    for path in scenario_files(scenario):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            try:
                sc = read_scenario(path)
            except ScenarioFileError as exc:
                skipped.append({"file": str(path), "reason": str(exc)})
                continue
            t1 = time.perf_counter()
            try:  # the env's build: a scene MuJoCo cannot build is a file error
                env = CommonRoadEnv(scenario=path, config=config, strict=True)
            except ScenarioFileError as exc:
                skipped.append({"file": str(path), "reason": str(exc)})
                continue
            t2 = time.perf_counter()
            phys = network_physics(NetworkSceneSpec(sc.lanelets, sc.obstacle_geometry(),
                                                    config.vehicle.physics_dt,
                                                    config.vehicle_params.car_spec()),
                                   config.vehicle_params, config.control.control_period,
                                   config.vehicle.dynamics)
            build = time.perf_counter() - t2
        raw = raw_step_factor(phys, env._replay_for(0), sc.start, config.control.control_period)
        sim = wall = 0.0
        records = []
        for k in range(episodes):
            t = time.perf_counter()
            record = run_episode(env, k)
            wall += time.perf_counter() - t
            sim += record["time_s"]
            records.append(record)
        solves = {key: [ms for r in records for ms in r.pop(key, [])]
                  for key in ("mpc_solve_ms", "mpc_solve_cpu_ms")}
        mpc = ({key: value for key, value in tracking_summary(records, solves).items()
                if key.startswith("mpc_")} if config.control.controller == "mpc" else {})
        out.append({"scenario_id": sc.scenario_id, "obstacles": len(sc.obstacles),
                    "read_seconds": t1 - t0, "build_seconds": build,
                    "sim_seconds": sim, "wall_seconds": wall,
                    "realtime_factor": sim / wall if wall > 0 else None,
                    "raw_step_realtime_factor": raw,
                    "raw_mj_step_realtime_factor": raw if isinstance(phys, NetworkPhysics)
                    else None, **mpc})
    return {"dynamics": config.vehicle.dynamics, "scenarios": out, "skipped": skipped}


def raw_step_factor(phys, replay, start, control_period: float = 0.05,
                    seconds: float = 2.0) -> float:
    """Simulated over wall seconds of the bare model from the start state, no controller: on
    MuJoCo ``mj_step`` alone (the obstacles where they are at the start, no replay writes);
    on ST / KS the model's ``step`` of a control period at a time, over ten times
    ``seconds`` (2 s of it take about a millisecond: too short to time on a loaded machine)."""
    import mujoco

    phys.reset(start.x, start.y, start.yaw, start.speed, start.yaw_rate, replay)
    if not isinstance(phys, NetworkPhysics):
        seconds *= 10.0
        periods = round(seconds / control_period)
        nstep = max(1, round(control_period / phys.dt))
        t = time.perf_counter()
        for _ in range(periods):
            phys.step(nstep)
        return seconds / (time.perf_counter() - t)
    n = round(seconds / phys.model.opt.timestep)
    t = time.perf_counter()
    mujoco.mj_step(phys.model, phys.data, nstep=n)
    return seconds / (time.perf_counter() - t)


def render_scenarios(out: str | Path, scenario: str | Path | list, config: ScenarioConfig, *,
                     camera: str = "chase", width: int = 640, height: int = 480, seed: int = 0,
                     episodes: int = 1, policy: Any = None) -> dict[str, Any]:
    """The rule's (or ``policy``'s) episodes (seeds ``seed`` ...) rendered one after the other
    into ``out`` (MP4, one frame per control period)."""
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
        record = run_episode(env, seed + k, policy)
        frames.extend(env.render())
        summary.append({"seed": seed + k, **{key: record[key] for key in
                                             ("scenario_id", "termination", "time_s")}})
    env.close()
    fps = env.metadata["render_fps"]
    write_atomic(Path(out), lambda tmp: encode_mp4(tmp, frames, fps))
    return {"video": str(out), "frames": len(frames), "fps": fps, "backend": backend,
            "episodes": summary}
