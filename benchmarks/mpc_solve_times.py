"""The MPC's solve-time distribution in the env: slot-rule episodes with controller='mpc', every
solve's wall and thread CPU time, as a histogram (PNG) and percentiles (JSON).

A solve is the whole MPC step of a sample period (reference, matrix updates, both QPs). On a
shared machine the wall time also holds the time other processes had the core; the CPU time
is what a core of its own would take.

    python benchmarks/mpc_solve_times.py [--episodes 50] [--out results/mpc/solve_times]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.base.files import save_figure, write_json
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.eval.metrics import percentile_figures

BUDGET_MS = 2.0  # the target: p99 within 2 ms on one core


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--out", default="results/mpc/solve_times",
                        help="writes OUT.png and OUT.json")
    args = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    env = LaneChangeEnv(controller="mpc")
    wall, cpu, fallbacks = [], [], 0
    for episode in rollout(env, SlotPolicy(env.config), range(args.episodes)):
        wall += episode.mpc_solve_ms
        cpu += episode.mpc_solve_cpu_ms
        fallbacks += episode.mpc_fallbacks
    figures = {"episodes": args.episodes, "solves": len(wall), "fallbacks": fallbacks,
               **percentile_figures("mpc_solve_ms", wall),
               **percentile_figures("mpc_solve_cpu_ms", cpu),
               "share_over_budget_wall": float(np.mean(np.array(wall) > BUDGET_MS)),
               "share_over_budget_cpu": float(np.mean(np.array(cpu) > BUDGET_MS))}
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    # From the fastest solve to past the budget: where the solves lie moves with the machine.
    fastest = min(min(wall), min(cpu))
    bins = np.logspace(np.log10(0.9 * fastest), np.log10(max(max(wall), 1.5 * BUDGET_MS)), 60)
    ax.hist(cpu, bins=bins, alpha=0.7, label="thread CPU time")
    ax.hist(wall, bins=bins, alpha=0.5, label="wall time (shared machine)")
    for value, style, colour, text in (
            (figures["mpc_solve_cpu_ms_p99"], "-", "C0", "CPU time p99"),
            (figures["mpc_solve_ms_p99"], "--", "C1", "wall time p99"),
            (BUDGET_MS, ":", "k", "budget")):
        ax.axvline(value, color=colour, ls=style, lw=1.2, label=f"{text}: {value:.2f} ms")
    ax.set_xscale("log")
    ax.set(xlabel="MPC solve time per sample period [ms]", ylabel="solves",
           title=f"slot-mpc, {args.episodes} episodes, {len(wall)} solves, one core")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, f"{args.out}.png", dpi=110)
    write_json(f"{args.out}.json", {**figures, "provenance": provenance()})
    print(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
