"""What torch's pinned AVX2 kernels cost (not a test): train and evaluate with each kernel setting.

    python benchmarks/kernel_cost.py [--episodes 400] [--eval-episodes 100] [--rounds 1]
        [--json PATH]

hrl-mujoco pins torch to its AVX2 kernels by default (hrl_mujoco/base/kernels.py), so that one
seed gives one curve on every x86-64 machine with AVX2. This runs, in fresh processes and
alternating, ``hrl-mujoco train --method hddqn-pid-lstm --seed 0 --episodes N`` and
``hrl-mujoco evaluate --checkpoint RUN --episodes M`` once with the default (pinned) setting and
once with HRL_MUJOCO_NATIVE_KERNELS=1 (the machine's own fastest kernels), and prints each wall
time and the ratio native / pinned. On an AVX2 machine the two settings run the same kernels;
the figures mean something on a machine with AVX-512 (the record names the CPU's vector
instruction set). Run it on an otherwise idle machine: the record keeps the 1-minute load at the
start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hrl_mujoco.base.provenance import begin, provenance

VARIANTS = {
    "pinned": {},  # the default: hrl_mujoco sets ATEN_CPU_CAPABILITY=avx2 itself
    "native": {"HRL_MUJOCO_NATIVE_KERNELS": "1"},
}
# A caller's own settings would decide the kernels in both variants: drop them.
DROPPED = ("ATEN_CPU_CAPABILITY", "ONEDNN_MAX_CPU_ISA", "HRL_MUJOCO_NATIVE_KERNELS")


def timed(command: list[str], extra: dict[str, str]) -> float:
    env = {k: v for k, v in os.environ.items() if k not in DROPPED} | extra
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=400, help="training episodes per run")
    p.add_argument("--eval-episodes", type=int, default=100)
    p.add_argument("--rounds", type=int, default=1, help="runs per variant, alternating")
    p.add_argument("--json", default=None, help="also write the figures here")
    ns = p.parse_args()
    begin(" ".join(["python", *sys.argv]))
    cli = [sys.executable, "-m", "hrl_mujoco.cli"]
    times: dict[str, dict[str, list[float]]] = {v: {"train": [], "evaluate": []} for v in VARIANTS}
    with tempfile.TemporaryDirectory(prefix="kernel_cost_") as tmp:
        for r in range(ns.rounds):
            for name, extra in VARIANTS.items():
                run = Path(tmp) / f"{name}_{r}"
                times[name]["train"].append(timed(
                    [*cli, "train", "--method", "hddqn-pid-lstm", "--seed", "0", "--episodes",
                     str(ns.episodes), "--out", str(run)], extra))
                times[name]["evaluate"].append(timed(
                    [*cli, "evaluate", "--checkpoint", str(run), "--episodes",
                     str(ns.eval_episodes)], extra))
                print(f"round {r} {name}: train {times[name]['train'][-1]:.1f} s, "
                      f"evaluate {times[name]['evaluate'][-1]:.1f} s", flush=True)
    best = {v: {k: min(t) for k, t in d.items()} for v, d in times.items()}
    ratio = {k: round(best["native"][k] / best["pinned"][k], 3) for k in ("train", "evaluate")}
    print(f"native / pinned (best of {ns.rounds}): train {ratio['train']}, "
          f"evaluate {ratio['evaluate']}")
    if ns.json:
        record = {"episodes": ns.episodes, "eval_episodes": ns.eval_episodes,
                  "rounds": ns.rounds, "seconds": times, "best_seconds": best,
                  "native_over_pinned": ratio, "provenance": provenance()}
        Path(ns.json).write_text(json.dumps(record, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
