"""Training benchmark (not a test): train one method, then evaluate it on held-out episodes.

    python benchmarks/train_bench.py [--method hddqn-pid-lstm] [--noise] [--episodes 2000]
        [--eval-episodes 200] [--eval-seed 0] [--seed 0] [--out DIR] [--json PATH]
        [--set NAME=VALUE ...]   (any other TrainConfig field, e.g. --set lstm_size=128)

Prints the training wall time, the peak RSS of this process, the episode at which the running
success rate of the learner (the last 100 epsilon-greedy episodes; warm-start episodes are not
counted) first reached 90%, and the evaluation metrics of the greedy policy; ``--json`` writes
them with the provenance record (command, code version, libraries, machine and its load at the
start and end, wall time). Evaluation episodes use seeds eval_seed + k (k < eval_episodes);
training episodes use seeds >= 2^31 (training.episode_seed), so the two never share a
scenario. Evaluation runs in the scenario the run trained in (its noise level included).
Targets: 2000 episodes in <= 10 minutes on the 2-core machine; without noise success >= 98%,
collision <= 2%, lane invasion 0%; with noise success >= 95%. Timings are noisy wherever other
processes share the cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import sys
import tempfile
import time
import types
from pathlib import Path
from typing import Any, get_args, get_type_hints

from hrl_mujoco.agent.greedy import load_checkpoint_policy
from hrl_mujoco.agent.run_log import read_progress
from hrl_mujoco.agent.training import TRAIN_SEED_BIT, WINDOW, TrainConfig, train
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.config import NOISE_STD
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.studies.evaluation import evaluate


def first_reached(rows: list[dict[str, str]], threshold: float = 90.0) -> int | None:
    """First episode whose window of the last WINDOW learning episodes has success >= threshold."""
    learning = [(int(r["episode"]), r["success"] == "1") for r in rows if r["warm_start"] == "0"]
    for i in range(WINDOW - 1, len(learning)):
        window = learning[i - WINDOW + 1:i + 1]
        if 100.0 * sum(s for _, s in window) / WINDOW >= threshold:
            return learning[i][0]
    return None


def parse_set(items: list[str]) -> dict[str, Any]:
    hints = get_type_hints(TrainConfig)
    out: dict[str, Any] = {}
    for item in items:
        name, _, text = item.partition("=")
        if name not in hints:
            raise SystemExit(f"--set: unknown TrainConfig field {name!r}")
        kind = hints[name]
        # An optional field (int | None, ...) reads as its type.
        if isinstance(kind, types.UnionType):
            kind = next(k for k in get_args(kind) if k is not type(None))
        out[name] = (text.lower() in ("1", "true", "yes")) if kind is bool else \
            int(text) if kind is int else float(text) if kind is float else text
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--method", default="hddqn-pid-lstm")
    p.add_argument("--noise", action="store_true")
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--eval-episodes", type=int, default=200)
    p.add_argument("--eval-seed", type=int, default=0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    p.add_argument("--json", default=None, help="also write the figures here")
    p.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    p.add_argument("--progress", action="store_true", help="show the progress bars")
    ns = p.parse_args()
    begin(" ".join(["python", *sys.argv]))
    if ns.eval_seed + ns.eval_episodes > TRAIN_SEED_BIT:
        raise SystemExit("evaluation seeds must stay below 2^31 (training seeds live above)")
    out = ns.out or tempfile.mkdtemp(prefix="train_bench_")
    args = TrainConfig(method=ns.method, episodes=ns.episodes, seed=ns.seed, out=out,
                       quiet=not ns.progress, **parse_set(ns.set))

    t0 = time.perf_counter()
    summary = train(args, noise_std=NOISE_STD if ns.noise else 0.0)
    train_wall = time.perf_counter() - t0
    rows = read_progress(out)
    policy = load_checkpoint_policy(out)
    overrides = policy.env_overrides
    metrics = evaluate(lambda: LaneChangeEnv(**overrides), policy, ns.eval_episodes,
                       ns.eval_seed, progress=ns.progress, desc="evaluate")
    peak_rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    learning = [r for r in rows if r["warm_start"] == "0"]
    tail = learning[-WINDOW:]
    figures = {
        "method": ns.method, "noise_std": policy.noise_std, "episodes": ns.episodes,
        "seed": ns.seed, "train_wall_seconds": round(train_wall, 1),
        "update_wall_seconds": round(summary["update_seconds"], 1),
        "eval_wall_seconds": round(metrics["wall_seconds"], 1),
        "peak_rss_mib": round(peak_rss_mib, 1),
        "first_episode_running_success_90": first_reached(rows),
        "final_running_success_rate": (100.0 * sum(r["success"] == "1" for r in tail)
                                       / max(len(tail), 1)),
        "updates": summary["updates"], "env_steps": sum(int(r["steps"]) for r in rows),
        "eval": {k: metrics[k] for k in ("success_rate", "collision_rate", "lane_invasion_rate",
                                         "total_average_reward", "episodes",
                                         "mean_episode_seconds", "terminations", "seed")},
        # The run folder is this machine's (a temporary one unless --out): not recorded.
        "train_args": {k: v for k, v in dataclasses.asdict(args).items() if k != "out"},
        "provenance": provenance(),
    }
    print(json.dumps(figures, indent=2))
    if ns.json:
        Path(ns.json).write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
