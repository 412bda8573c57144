"""Episode outcomes and their aggregation into the paper's Table I figures."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class EpisodeResult:
    success: bool
    collision: bool
    lane_invasion: bool  # at least one lane invasion during the episode
    total_reward: float  # option + planner reward, summed over the episode
    option_reward: float
    planner_reward: float
    sim_seconds: float  # simulated duration
    steps: int  # decisions (environment steps)
    termination: str
    # Per-episode figures averaged over the episodes that have them (smoothness, min gap, time
    # to goal); NaN or absent where not measured.
    extra: dict[str, float] = field(default_factory=dict)
    # Counts summed over the episodes (the MPC's fallbacks, limit violations).
    counts: dict[str, int] = field(default_factory=dict)
    # Samples pooled over the episodes and summarised by percentiles (the MPC's solve times).
    samples: dict[str, list[float]] = field(default_factory=dict)


def percentile_figures(key: str, values: Sequence[float]) -> dict[str, float | None]:
    """The median, 99th percentile and largest of ``values`` as ``<key>_p50``, ``<key>_p99``
    and ``<key>_max`` (None without values)."""
    if not len(values):
        return {f"{key}_p50": None, f"{key}_p99": None, f"{key}_max": None}
    p50, p99 = np.percentile(values, [50, 99])
    return {f"{key}_p50": float(p50), f"{key}_p99": float(p99), f"{key}_max": float(max(values))}


def aggregate(results: Iterable[EpisodeResult], wall_seconds: float) -> dict[str, Any]:
    """The metrics keys of docs/DESIGN.md section 4; rates in percent, as in the paper."""
    results = list(results)
    n = len(results)
    if n == 0:
        raise ValueError("no episodes to aggregate")

    def rate(flag: str) -> float:
        return 100.0 * sum(getattr(r, flag) for r in results) / n

    extra_keys = sorted({k for r in results for k in r.extra})
    extras = {}
    for key in extra_keys:
        values = [r.extra[key] for r in results if key in r.extra and math.isfinite(r.extra[key])]
        extras[key] = sum(values) / len(values) if values else None
    counts = {key: sum(r.counts.get(key, 0) for r in results)
              for key in sorted({k for r in results for k in r.counts})}
    for key in sorted({k for r in results for k in r.samples}):
        counts.update(percentile_figures(key, [x for r in results for x in r.samples[key]]))
    return {
        "success_rate": rate("success"),
        "collision_rate": rate("collision"),
        "lane_invasion_rate": rate("lane_invasion"),
        "total_average_reward": sum(r.total_reward for r in results) / n,
        "option_average_reward": sum(r.option_reward for r in results) / n,
        "planner_average_reward": sum(r.planner_reward for r in results) / n,
        "episodes": n,
        "mean_episode_seconds": sum(r.sim_seconds for r in results) / n,
        "mean_decisions": sum(r.steps for r in results) / n,
        "terminations": dict(sorted(Counter(r.termination for r in results).items())),
        "wall_seconds": wall_seconds,
        **extras,
        **counts,
    }
