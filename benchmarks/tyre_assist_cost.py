"""What the friction peak and the driver assists cost per control period: the env driven by the
slot policy over the same seeds with tyre_model 'coulomb' and no traction or stability control
('as_is'), with tyre_model='peak', with the peak and both assists (each set explicitly,
whatever the vehicle's defaults), and the first and last on a road with a friction patch
(road_friction.py); interleaved in rounds, medians of the per-round figures, in wall time and
in the thread's CPU time (on a shared machine the wall time also holds other processes' turns).
Measures and prints (not a test); ``--json`` also writes the figures with the provenance record
(command, code version, libraries, machine and its load at the start and end, wall time).

    OMP_NUM_THREADS=1 python benchmarks/tyre_assist_cost.py [episodes per round] [rounds]
        [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout

VARIANTS = {
    "as_is": {"tyre_model": "coulomb", "traction_control": False, "stability_control": False},
    "peak": {"tyre_model": "peak", "traction_control": False, "stability_control": False},
    "peak_tc_sc": {"tyre_model": "peak", "traction_control": True, "stability_control": True},
    # A patch of ice the car crosses (x 20 to 40 m, before the obstacle): every physics step
    # then reads the mu under each wheel.
    "as_is_patch": {"tyre_model": "coulomb", "traction_control": False,
                    "stability_control": False, "friction_patches": ((20.0, 40.0, 0.2),)},
    "peak_tc_sc_patch": {"tyre_model": "peak", "traction_control": True,
                         "stability_control": True, "friction_patches": ((20.0, 40.0, 0.2),)},
}


def run(env: LaneChangeEnv, seeds: list[int]) -> tuple[float, float, float]:
    """(wall seconds, the thread's CPU seconds, simulated seconds)."""
    start, cpu = time.perf_counter(), time.thread_time()
    simulated = sum(e.sim_seconds for e in rollout(env, SlotPolicy(env.config), seeds))
    return time.perf_counter() - start, time.thread_time() - cpu, simulated


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("episodes", type=int, nargs="?", default=5, help="episodes per round")
    parser.add_argument("rounds", type=int, nargs="?", default=3)
    parser.add_argument("--json", default=None, help="also write the figures here")
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    episodes, rounds = a.episodes, a.rounds
    envs = {name: LaneChangeEnv(**fields) for name, fields in VARIANTS.items()}
    period = envs["as_is"].config.control.control_period
    per_period: dict[str, list[float]] = {name: [] for name in VARIANTS}
    cpu_per_period: dict[str, list[float]] = {name: [] for name in VARIANTS}
    factor: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for r in range(rounds):
        seeds = list(range(100 * r, 100 * r + episodes))
        for name, env in envs.items():
            wall, cpu, simulated = run(env, seeds)
            per_period[name].append(1e6 * wall / (simulated / period))
            cpu_per_period[name].append(1e6 * cpu / (simulated / period))
            factor[name].append(simulated / wall)
    base = statistics.median(per_period["as_is"])
    cpu_base = statistics.median(cpu_per_period["as_is"])
    figures = {}
    for name in VARIANTS:
        us = statistics.median(per_period[name])
        cpu = statistics.median(cpu_per_period[name])
        ratio = statistics.median(x / y for x, y in zip(factor[name], factor["as_is"]))
        figures[name] = {"us_per_control_period": us, "cpu_us_per_control_period": cpu,
                         "realtime_factor": statistics.median(factor[name]),
                         "realtime_factor_over_as_is": ratio}
        print(f"{name:16s} {us:8.1f} us per control period (+{us - base:6.1f}), CPU {cpu:7.1f} "
              f"us (+{cpu - cpu_base:6.1f}), real-time factor "
              f"{statistics.median(factor[name]):6.1f}x, {ratio:.3f} of as_is")
    if a.json:
        record = {"episodes_per_round": episodes, "rounds": rounds, "variants": VARIANTS,
                  "medians": figures, "provenance": provenance()}
        Path(a.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
