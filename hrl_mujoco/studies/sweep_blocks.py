"""The sweep's published figures (hrl_mujoco/studies/sweep.py's results/sweep): each policy over
friction and delay, and the agents trained on fixed and on drawn friction (docs/scenarios.md).
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table, number, span
from hrl_mujoco.studies.blocks import BlockSpec, Sources

SWEEP_METHODS = "results/sweep/methods/sweep.csv"
SWEEP_RANDOMIZED = "results/sweep/randomized/sweep.csv"


def _by_policy(rows: list[dict[str, str]]) -> dict[str, list[dict[str, str]]]:
    out: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        out.setdefault(row["policy"], []).append(row)
    return out


def _point(row: dict[str, str]) -> str:
    return f"mu {float(row['tyre_friction']):g}, delay {1000 * float(row['actuator_delay']):g} ms"


def sweep_methods(src: Sources) -> str:
    """docs/scenarios.md: each policy of results/sweep/methods over its friction and delay
    points: its success range (and the point of its lowest), its largest collision and lane
    invasion rates and its lateral jerk range."""
    rows = []
    for policy, points in _by_policy(src.csv(SWEEP_METHODS)).items():
        success = [float(r["success_rate"]) for r in points]
        lowest = min(points, key=lambda r: float(r["success_rate"]))
        jerk = [float(r["jerk_lat_rms"]) for r in points]
        rows.append([policy, span(success, 0),
                     _point(lowest) if min(success) < max(success) else "-",
                     number(max(float(r["collision_rate"]) for r in points), 0),
                     number(max(float(r["lane_invasion_rate"]) for r in points), 0),
                     span(jerk, 2)])
    return markdown_table(["Policy", "Success % over the points", "lowest at",
                           "Collision %, highest", "Lane invasion %, highest",
                           "Lat. jerk RMS m/s³"], rows)


def sweep_randomized(src: Sources) -> str:
    """docs/scenarios.md: success of the agent trained on friction 1.0 against the one trained
    on friction drawn per episode, at each friction of results/sweep/randomized."""
    by_policy = _by_policy(src.csv(SWEEP_RANDOMIZED))
    frictions = sorted({float(r["tyre_friction"]) for r in src.csv(SWEEP_RANDOMIZED)},
                       reverse=True)
    rows = [[policy] + [number(next(float(r["success_rate"]) for r in points
                                    if float(r["tyre_friction"]) == mu), 0)
                        for mu in frictions]
            for policy, points in by_policy.items()]
    return markdown_table(["Policy"] + [f"success % at mu {mu:g}" for mu in frictions], rows)


BLOCKS: dict[str, BlockSpec] = {
    "sweep-methods": BlockSpec((SWEEP_METHODS,), sweep_methods),
    "sweep-randomized": BlockSpec((SWEEP_RANDOMIZED,), sweep_randomized),
}
