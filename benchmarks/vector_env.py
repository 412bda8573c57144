"""Throughput of the vector env (hrl_mujoco/envs/vector.py) against one env: simulated seconds
per wall second of slot-policy episodes, one env stepping its seeds one after the other, and
``num_envs`` scenes stepped together in each mode (worker processes, a thread pool, in turn),
interleaved in rounds; the ratios are the medians of the per-round ratios. The CPU time
each run took per simulated second (the worker processes' included) says what the parallel
modes cost beyond the scenes' own work. Also what
``mujoco.rollout`` would give: N scenes' physics batches of one control period (``substeps``
steps each) in one multithreaded rollout call against the same batches with ``mj_step`` one
scene after the other; the env's Python around the batches does not run in parallel there.
Measures and prints the machine's load with it (not a test); ``--json`` also writes the figures
with the provenance record (command, code version, libraries, machine and its load at the start
and end, wall time) and the 1-minute load after every round.

    OMP_NUM_THREADS=1 python benchmarks/vector_env.py [--num-envs 2] [--episodes 8] [--rounds 3]
        [--modes process,thread,sync] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.vector import LaneChangeVectorEnv


def cpu_seconds(vec: LaneChangeVectorEnv | None = None) -> float:
    """CPU time of this process and (Linux) of the vector env's worker processes so far."""
    total = time.process_time()
    ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    for proc in getattr(vec, "_procs", []):
        try:
            with open(f"/proc/{proc.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / ticks  # utime, stime
        except OSError:
            return math.nan
    return total


def single_run(env: LaneChangeEnv, seeds: list[int]) -> tuple[float, float]:
    """(wall seconds, simulated seconds) of one env playing the seeds in turn."""
    policy, simulated = SlotPolicy(env.config), 0.0
    start = time.perf_counter()
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        simulated += info["sim_time"]
    return time.perf_counter() - start, simulated


def vector_run(vec: LaneChangeVectorEnv, seeds: list[int]) -> tuple[float, float]:
    """(wall seconds, simulated seconds) of the vector env playing the seeds, num_envs at a
    time (each group reset together; a sub-env that finished early goes on with its next
    episode until the group's last one ends, and those steps count too)."""
    policy, n, simulated = SlotPolicy(), vec.num_envs, 0.0
    start = time.perf_counter()
    for first in range(0, len(seeds), n):
        group = seeds[first:first + n]
        group += [group[-1]] * (n - len(group))
        obs, _ = vec.reset(seed=group)
        done = np.zeros(n, dtype=bool)
        while not done.all():
            obs, _, terminated, truncated, info = vec.step(np.stack([policy(o) for o in obs]))
            simulated += float(np.sum(info["step_duration"]))
            done |= terminated | truncated
    return time.perf_counter() - start, simulated


def rollout_batches(n: int, periods: int = 400) -> dict[str, float]:
    """Microseconds per control period for n scenes' physics batches: mj_step one scene after
    the other, and one mujoco.rollout call over the n scenes with n threads."""
    from mujoco import rollout

    envs = [LaneChangeEnv() for _ in range(n)]
    for k, env in enumerate(envs):
        env.reset(seed=k)
    models = [env.physics.model for env in envs]
    datas = [env.physics.data for env in envs]
    substeps = envs[0].config.substeps
    start = time.perf_counter()
    for _ in range(periods):
        for m, d in zip(models, datas):
            mujoco.mj_step(m, d, nstep=substeps)
    serial = time.perf_counter() - start
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    size = mujoco.mj_stateSize(models[0], spec)
    state = np.empty((n, size))
    thread_data = [mujoco.MjData(m) for m in models]
    with rollout.Rollout(nthread=n) as runner:
        start = time.perf_counter()
        for _ in range(periods):
            for k, (m, d) in enumerate(zip(models, datas)):
                mujoco.mj_getState(m, d, state[k], spec)
            runner.rollout(models, thread_data, state, nstep=substeps)
        parallel = time.perf_counter() - start
    return {"serial_us": 1e6 * serial / periods, "rollout_us": 1e6 * parallel / periods}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=8, help="per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--modes", default="process,thread,sync")
    parser.add_argument("--json", default=None, help="also write the figures here")
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    modes = a.modes.split(",")
    single = LaneChangeEnv()
    vectors = {mode: LaneChangeVectorEnv(a.num_envs, mode=mode) for mode in modes}
    rates: dict[str, list[float]] = {"single": [], **{m: [] for m in modes}}
    cpu: dict[str, float] = {"single": 0.0, **{m: 0.0 for m in modes}}
    simulated: dict[str, float] = {"single": 0.0, **{m: 0.0 for m in modes}}
    ratios: dict[str, list[float]] = {m: [] for m in modes}
    loads = [os.getloadavg()[0]]
    for r in range(a.rounds):
        seeds = list(range(1000 * r, 1000 * r + a.episodes))
        before = cpu_seconds()
        wall, sim = single_run(single, seeds)
        cpu["single"] += cpu_seconds() - before
        simulated["single"] += sim
        rates["single"].append(sim / wall)
        for mode, vec in vectors.items():
            before = cpu_seconds(vec)
            wall, sim = vector_run(vec, seeds)
            cpu[mode] += cpu_seconds(vec) - before
            simulated[mode] += sim
            rates[mode].append(sim / wall)
            ratios[mode].append(rates[mode][-1] / rates["single"][-1])
        loads.append(os.getloadavg()[0])
    for vec in vectors.values():
        vec.close()
    per_sim = {k: cpu[k] / simulated[k] for k in cpu}
    print(f"{a.num_envs} scenes, {a.episodes} episodes a round, {a.rounds} rounds, "
          f"{os.cpu_count()} cores, 1-minute load {min(loads):.1f} to {max(loads):.1f}")
    print("| run | real-time factor (median) | over one env (median of rounds) | CPU seconds "
          "per simulated second, over one env's |")
    print("| --- | --- | --- | --- |")
    print(f"| one env | {statistics.median(rates['single']):.0f} | 1 | 1 |")
    for mode in modes:
        print(f"| vector, {mode} | {statistics.median(rates[mode]):.0f} | "
              f"{statistics.median(ratios[mode]):.2f} | "
              f"{per_sim[mode] / per_sim['single']:.3f} |")
    batches = rollout_batches(a.num_envs)
    print(f"physics batches of one control period, {a.num_envs} scenes: mj_step in turn "
          f"{batches['serial_us']:.0f} us, mujoco.rollout ({a.num_envs} threads) "
          f"{batches['rollout_us']:.0f} us ({batches['serial_us'] / batches['rollout_us']:.2f}x)")
    if a.json:
        runs = {"single": {"realtime_factor": statistics.median(rates["single"]),
                           "realtime_factor_rounds": rates["single"], "over_single": 1.0,
                           "cpu_per_simulated_over_single": 1.0,
                           "simulated_seconds": simulated["single"]}}
        for mode in modes:
            runs[mode] = {"realtime_factor": statistics.median(rates[mode]),
                          "realtime_factor_rounds": rates[mode],
                          "over_single": statistics.median(ratios[mode]),
                          "over_single_rounds": ratios[mode],
                          "cpu_per_simulated_over_single": per_sim[mode] / per_sim["single"],
                          "simulated_seconds": simulated[mode]}
        record = {"num_envs": a.num_envs, "episodes_per_round": a.episodes, "rounds": a.rounds,
                  "modes": modes, "runs": runs, "rollout_batches": batches,
                  "load_average_1min_rounds": loads, "provenance": provenance()}
        Path(a.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
