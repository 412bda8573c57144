"""Seeded episodes played in forked worker processes, each with its own env: the results of
``evaluate(..., num_envs=N)``.

Every episode depends on its seed alone (the env resets the model values it rewrites, and the
policy is reset at each episode's start), so the worker that plays an episode does not change
it. The workers are forked from the caller, so the env factory and the policy need not be
picklable; the results come back in seed order. Where the platform cannot fork, the episodes
run here, one after the other.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from hrl_mujoco.envs.rollout import rollout

_job: dict[str, Any] = {}  # the forked workers' env factory, policy and result function
_env: list[Any] = []  # the worker's env, built once


def _play(seed: int) -> Any:
    if not _env:
        _env.append(_job["make_env"]())
    episode = next(rollout(_env[0], _job["policy"], [seed], trace=_job["trace"]))
    return _job["result"](episode)


def parallel_results(make_env: Callable[[], Any], policy: Any, seeds: Iterable[int],
                     workers: int, result: Callable[[Any], Any], trace: bool) -> Iterator[Any]:
    """``result(episode)`` for each seed, in seed order, the episodes spread over ``workers``
    forked processes."""
    seeds = list(seeds)
    _job.update(make_env=make_env, policy=policy, result=result, trace=trace)
    if "fork" not in mp.get_all_start_methods():
        env = make_env()
        try:
            for episode in rollout(env, policy, seeds, trace=trace):
                yield result(episode)
        finally:
            env.close()
        return
    try:
        with mp.get_context("fork").Pool(workers) as pool:
            yield from pool.imap(_play, seeds)
    finally:
        _job.clear()
