"""Evaluation runs: a policy over seeded episodes, with a progress bar, to the metrics dict."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from tqdm import tqdm

from hrl_mujoco.envs.control import gains_file, mpc_limits
from hrl_mujoco.envs.lane_change import TRACE_FIELDS, LaneChangeEnv
from hrl_mujoco.envs.planner import CHOICE_NAMES, LANE_CHANGE
from hrl_mujoco.envs.rollout import Episode, Policy, rollout
from hrl_mujoco.eval.metrics import EpisodeResult, aggregate
from hrl_mujoco.eval.smoothness import smoothness_figures, trace_signals
from hrl_mujoco.eval.tracking import Limits, limit_violations, tracking_figures


def episode_result(episode: Episode, limits: Limits | None = None,
                   mpc: bool = False) -> EpisodeResult:
    """The metrics record of an episode; with a trace, the smoothness and tracking figures
    (eval/smoothness.py, eval/tracking.py), the minimum gap to any car [m] and, on success,
    the time to the goal [s] as extras, and the control periods past ``limits`` as counts;
    with ``mpc``, the MPC's solves and fallbacks (counts) and solve times (samples)."""
    extra: dict[str, float] = {}
    counts: dict[str, int] = {}
    if len(episode.trace) >= 3:
        signals = trace_signals(episode.trace, TRACE_FIELDS)
        extra = smoothness_figures(signals)
        extra.update(tracking_figures(signals["cross_track"], signals["lane_change"],
                                      signals["choice"], signals["speed"],
                                      CHOICE_NAMES[LANE_CHANGE]))
        extra["min_gap_m"] = episode.min_gap
        extra["time_to_goal_s"] = episode.sim_seconds if episode.success else math.nan
        if limits is not None:
            counts = limit_violations(signals["t"], signals["steer"], signals["accel_long"],
                                      signals["jerk_long"], limits)
    if not math.isnan(episode.max_sideslip):
        extra["max_sideslip_rad"] = episode.max_sideslip
    samples: dict[str, list[float]] = {}
    if mpc:
        counts.update(mpc_solves=episode.mpc_solves, mpc_fallbacks=episode.mpc_fallbacks)
        samples.update(mpc_solve_ms=episode.mpc_solve_ms,
                       mpc_solve_cpu_ms=episode.mpc_solve_cpu_ms)
    return EpisodeResult(success=episode.success, collision=episode.collision,
                         lane_invasion=episode.lane_invasion, total_reward=episode.total_reward,
                         option_reward=episode.option_reward,
                         planner_reward=episode.planner_reward, sim_seconds=episode.sim_seconds,
                         steps=episode.steps, termination=episode.termination, extra=extra,
                         counts=counts, samples=samples)


def evaluate(make_env: Callable[[], LaneChangeEnv], policy: Policy, episodes: int, seed: int,
             progress: bool = True, desc: str = "evaluate",
             detailed: bool = False, num_envs: int = 1) -> dict[str, Any]:
    """Episode k uses seed ``seed + k``: the same seeds give the same episodes for every method.
    ``detailed`` adds the smoothness, tracking, gap and time-to-goal figures and the counts of
    control periods past the MPC's limits (those of the scenario, for any tracker).
    ``num_envs`` > 1 plays the episodes in that many forked worker processes, each with its own
    env (studies/parallel_episodes.py); the results are the same, in seed order."""
    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    if num_envs <= 0:
        raise ValueError(f"num_envs must be > 0, got {num_envs}")
    env = make_env()
    limits = mpc_limits(env.config) if detailed else None
    mpc = env.config.control.controller == "mpc"
    results: list[EpisodeResult] = []
    start = time.perf_counter()
    bar = tqdm(total=episodes, desc=desc, unit="ep", disable=not progress, dynamic_ncols=True)
    seeds = range(seed, seed + episodes)
    if num_envs > 1 and episodes > 1:
        from hrl_mujoco.studies.parallel_episodes import parallel_results

        env.close()
        played = parallel_results(make_env, policy, seeds, min(num_envs, episodes),
                                  lambda e: episode_result(e, limits, mpc), detailed)
    else:
        played = (episode_result(e, limits, mpc) for e in rollout(env, policy, seeds,
                                                                  trace=detailed))
    for result in played:
        results.append(result)
        n = len(results)
        bar.update(1)
        bar.set_postfix(success=f"{100 * sum(r.success for r in results) / n:.0f}%",
                        collision=f"{100 * sum(r.collision for r in results) / n:.0f}%",
                        ret=f"{sum(r.total_reward for r in results) / n:.0f}")
    bar.close()
    env.close()
    metrics = aggregate(results, time.perf_counter() - start)
    if env.config.task.loss_of_control_sideslip > 0.0:
        metrics["loss_of_control_rate"] = 100.0 * sum(
            r.termination == "loss_of_control" for r in results) / len(results)
    metrics["seed"] = seed
    return metrics


def evaluate_policy(spec: str, episodes: int, seed: int, config: Any,
                    progress: bool = True, num_envs: int = 1) -> dict[str, Any]:
    """The detailed metrics of a policy spec (``slot-pid`` or a run folder) in the scenario
    the run trained in, with ``config``'s own fields (those it sets apart from the defaults:
    noise, gains, the preset's) on top. Bad input: UserError / ValueError before any episode
    runs. The metrics record the scenario fields the episodes ran with."""
    from hrl_mujoco.agent.policies import load_policy

    label, policy, run = load_policy(spec, config)
    metrics = evaluate(lambda: LaneChangeEnv(config=run), policy, episodes, seed,
                       progress=progress, desc=label, detailed=True, num_envs=num_envs)
    metrics.update(method=getattr(policy, "method", spec), policy=label,
                   checkpoint=None if label == spec else spec,
                   noise_std=run.observation.noise_std, scenario=run.overrides(),
                   gains_file=gains_file(run))
    return metrics
