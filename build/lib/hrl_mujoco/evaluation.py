"""Evaluation runs: a policy over seeded episodes, with a progress bar, to the metrics dict."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from tqdm import tqdm

from hrl_mujoco.env import TRACE_FIELDS, LaneChangeEnv
from hrl_mujoco.eval.metrics import EpisodeResult, aggregate
from hrl_mujoco.eval.smoothness import smoothness_figures, trace_signals
from hrl_mujoco.rollout import Episode, Policy, rollout


def episode_result(episode: Episode) -> EpisodeResult:
    """The metrics record of an episode; with a trace, the smoothness figures
    (eval/smoothness.py), the minimum gap to any car [m] and, on success, the time to the goal
    [s] as extras."""
    extra: dict[str, float] = {}
    if len(episode.trace) >= 3:
        extra = smoothness_figures(trace_signals(episode.trace, TRACE_FIELDS))
        extra["min_gap_m"] = episode.min_gap
        extra["time_to_goal_s"] = episode.sim_seconds if episode.success else math.nan
    return EpisodeResult(success=episode.success, collision=episode.collision,
                         lane_invasion=episode.lane_invasion, total_reward=episode.total_reward,
                         option_reward=episode.option_reward,
                         planner_reward=episode.planner_reward, sim_seconds=episode.sim_seconds,
                         steps=episode.steps, termination=episode.termination, extra=extra)


def evaluate(make_env: Callable[[], LaneChangeEnv], policy: Policy, episodes: int, seed: int,
             progress: bool = True, desc: str = "evaluate",
             detailed: bool = False) -> dict[str, Any]:
    """Episode k uses seed ``seed + k``: the same seeds give the same episodes for every method.
    ``detailed`` adds the smoothness, gap and time-to-goal figures."""
    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    env = make_env()
    results: list[EpisodeResult] = []
    start = time.perf_counter()
    bar = tqdm(total=episodes, desc=desc, unit="ep", disable=not progress, dynamic_ncols=True)
    for episode in rollout(env, policy, range(seed, seed + episodes), trace=detailed):
        results.append(episode_result(episode))
        n = len(results)
        bar.update(1)
        bar.set_postfix(success=f"{100 * sum(r.success for r in results) / n:.0f}%",
                        collision=f"{100 * sum(r.collision for r in results) / n:.0f}%",
                        ret=f"{sum(r.total_reward for r in results) / n:.0f}")
    bar.close()
    env.close()
    metrics = aggregate(results, time.perf_counter() - start)
    metrics["seed"] = seed
    return metrics


def evaluate_policy(spec: str, episodes: int, seed: int, scenario: dict[str, Any],
                    progress: bool = True) -> dict[str, Any]:
    """The detailed metrics of a policy spec (``slot-pid`` or a run folder) in the scenario
    the run trained in, with ``scenario`` fields on top (noise, gains). Bad input: UserError /
    ValueError before any episode runs."""
    from hrl_mujoco.policies import load_policy

    label, policy, policy_overrides = load_policy(spec, scenario)
    overrides = {**policy_overrides, **scenario}
    LaneChangeEnv(**overrides).close()  # validates config and gains before any work
    metrics = evaluate(lambda: LaneChangeEnv(**overrides), policy, episodes, seed,
                       progress=progress, desc=label, detailed=True)
    metrics.update(method=getattr(policy, "method", spec), policy=label,
                   checkpoint=None if label == spec else spec,
                   noise_std=overrides.get("noise_std", 0.0))
    return metrics
