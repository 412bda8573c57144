"""Evaluation runs: a policy over seeded episodes, with a progress bar, to the metrics dict."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from tqdm import tqdm

from eval.metrics import EpisodeResult, aggregate
from eval.smoothness import smoothness_figures, trace_signals
from hrl_mujoco.env import TRACE_FIELDS, LaneChangeEnv


class Policy(Protocol):
    def reset(self) -> None: ...

    def __call__(self, obs: np.ndarray) -> tuple[int, int]: ...


def run_episode(env: LaneChangeEnv, policy: Policy, seed: int,
                detailed: bool = False) -> EpisodeResult:
    """One seeded episode. ``detailed`` adds the smoothness figures (eval/smoothness.py), the
    minimum gap to any car [m] and, on success, the time to the goal [s]."""
    env.record_trace = detailed
    obs, _ = env.reset(seed=seed)
    policy.reset()
    total = option = plan = 0.0
    invaded = collided = False
    steps = 0
    trace: list = []
    min_gap = math.inf
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if detailed:
            trace.extend(info["trace"])
            min_gap = min(min_gap, info["min_gap"])
        total += reward
        option += info["reward_option"]
        plan += info["reward_planner"]
        invaded |= info["lane_invasion"]
        collided |= info["collision"]
        steps += 1
        if terminated or truncated:
            break
    extra: dict[str, float] = {}
    if detailed and len(trace) >= 3:
        extra = smoothness_figures(trace_signals(trace, TRACE_FIELDS))
        extra["min_gap_m"] = min_gap
        extra["time_to_goal_s"] = info["sim_time"] if info["success"] else math.nan
    env.record_trace = False
    return EpisodeResult(success=info["success"], collision=collided, lane_invasion=invaded,
                         total_reward=total, option_reward=option, planner_reward=plan,
                         sim_seconds=info["sim_time"], steps=steps,
                         termination=info["termination"], extra=extra)


def evaluate(make_env: Callable[[], LaneChangeEnv], policy: Policy, episodes: int, seed: int,
             progress: bool = True, desc: str = "evaluate",
             detailed: bool = False) -> dict[str, Any]:
    """Episode k uses seed ``seed + k``: the same seeds give the same episodes for every method."""
    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    env = make_env()
    results: list[EpisodeResult] = []
    start = time.perf_counter()
    bar = tqdm(range(episodes), desc=desc, unit="ep", disable=not progress, dynamic_ncols=True)
    for k in bar:
        results.append(run_episode(env, policy, seed + k, detailed))
        n = len(results)
        bar.set_postfix(success=f"{100 * sum(r.success for r in results) / n:.0f}%",
                        collision=f"{100 * sum(r.collision for r in results) / n:.0f}%",
                        ret=f"{sum(r.total_reward for r in results) / n:.0f}")
    env.close()
    metrics = aggregate(results, time.perf_counter() - start)
    metrics["seed"] = seed
    return metrics
