"""Episode outcomes and their aggregation into the paper's Table I figures."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any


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
    }
