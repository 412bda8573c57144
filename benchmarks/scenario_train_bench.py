"""Training benchmark on scenario files (not a test): one training run on a set's train part,
and where its time goes.

    OMP_NUM_THREADS=1 python benchmarks/scenario_train_bench.py \
        --scenario results/commonroad/benchmark/set/real [--split train] [--episodes 2000] \
        [--seed 0] [--set NAME=VALUE ...] [--json PATH]

``--set`` takes any TrainConfig field (e.g. ``--set actions=proposals --set
warmup_episodes=100``). Prints, and writes with ``--json`` beside the provenance record
(command, code version, machine and its 1-minute load at the start and the end):

- ``setup_seconds``: building the trainer: reading every train file and building its scene
  once (the env checks them all), the networks;
- ``loop_seconds``: the training loop, of which ``update_seconds`` in the gradient updates
  after the episodes, ``pretrain_seconds`` in the DQfD pre-training's,
  ``workers_start_seconds`` in starting the rollout workers (``num_envs`` > 1: each worker
  builds its own env, every train file's scene, as the setup does), and ``env_seconds`` the
  rest (the episodes: physics, tracker, traffic, observation, the policy's forward passes,
  the warm start's planner, logging and checkpoints);
- the episodes, env steps and updates, the peak RSS, and the target: the run within
  TARGET_SECONDS (2 h on the 2-core machine).

Timings mean something only on an otherwise idle machine: compare the recorded loads.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

from train_bench import parse_set  # benchmarks/train_bench.py: --set NAME=VALUE fields

from hrl_mujoco.agent.run_log import read_progress
from hrl_mujoco.agent.scenario_training import ScenarioTrainer
from hrl_mujoco.agent.training import TrainConfig
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.commonroad.split import split_folder

TARGET_SECONDS = 2 * 3600.0


def _timed(trainer: ScenarioTrainer, name: str) -> list[float]:
    """Wrap ``trainer``'s method ``name`` to add its wall time to the returned cell."""
    spent = [0.0]
    method = getattr(trainer, name)

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t0

    setattr(trainer, name, timed)
    return spent


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", required=True, help="a folder of scenario files")
    p.add_argument("--split", default="train")
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    p.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    p.add_argument("--json", default=None)
    ns = p.parse_args()
    begin(" ".join(["python", *sys.argv]))
    split = split_folder(ns.scenario)
    files = [str(f) for f in split.files(ns.split)]
    out = ns.out or tempfile.mkdtemp(prefix="scenario_train_bench_")
    args = TrainConfig(episodes=ns.episodes, seed=ns.seed, out=out, quiet=True,
                       **parse_set(ns.set))
    t0 = time.perf_counter()
    trainer = ScenarioTrainer(args, files, split=split.record(ns.split))
    setup = time.perf_counter() - t0
    pretrain = _timed(trainer, "_pretrain")
    workers_start = _timed(trainer, "_start_workers")
    summary = trainer.run()
    rows = read_progress(out)
    loop = summary["wall_seconds"]
    figures = {
        "files": len(files), "episodes": ns.episodes, "seed": ns.seed,
        "wall_seconds": round(time.perf_counter() - t0, 1), "setup_seconds": round(setup, 1),
        "loop_seconds": round(loop, 1), "update_seconds": round(summary["update_seconds"], 1),
        "pretrain_seconds": round(pretrain[0], 1),
        "workers_start_seconds": round(workers_start[0], 1),
        "env_seconds": round(loop - summary["update_seconds"] - pretrain[0] - workers_start[0], 1),
        "updates": summary["updates"], "env_steps": sum(int(r["steps"]) for r in rows),
        "sim_seconds": round(sum(float(r["sim_seconds"]) for r in rows), 1),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
        "target_seconds": TARGET_SECONDS,
        "train_args": {k: v for k, v in vars(args).items() if k != "out"},
        "provenance": provenance(),
    }
    figures["within_target"] = figures["wall_seconds"] <= TARGET_SECONDS
    print(json.dumps(figures, indent=2))
    if ns.json:
        Path(ns.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
