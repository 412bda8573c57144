"""Evaluation figures split by outcome: the successful episodes' smoothness and limit counts
apart from the collisions' (whose crash impacts dominate the all-episode jerk), for a policy
spec under the scenario's settings. Used for the noisy PID vs MPC comparison in
results/mpc/report.md.

    python benchmarks/outcome_split.py slot-mpc --noise [--episodes 200] [--seed 0]
        [--json results/mpc/outcome_split_slot-mpc_noise.json]

``--json`` also writes the figures with the provenance record (command, code version,
libraries, machine, wall time).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hrl_mujoco.agent.policies import load_policy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.config import NOISE_STD, ScenarioConfig
from hrl_mujoco.envs.control import mpc_limits
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.eval.metrics import aggregate
from hrl_mujoco.studies.evaluation import episode_result

FIGURES = ("jerk_lat_rms", "jerk_long_rms", "lateral_rms_follow_m", "lateral_rms_change_m",
           "violations_jerk", "violations_accel", "violations_steer", "violations_steer_rate")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="slot-pid, slot-mpc, slot-direct or a run folder")
    parser.add_argument("--noise", action="store_true", help=f"observation noise {NOISE_STD}")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0, help="first episode's seed")
    parser.add_argument("--json", default=None, help="also write the figures here")
    args = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    scenario = ScenarioConfig.from_overrides(noise_std=NOISE_STD if args.noise else 0.0)
    label, policy, run = load_policy(args.policy, scenario)
    env = LaneChangeEnv(config=run)
    limits, mpc = mpc_limits(env.config), env.config.control.controller == "mpc"
    split: dict[str, list] = {"success": [], "other": []}
    for episode in rollout(env, policy, range(args.seed, args.seed + args.episodes), trace=True):
        split["success" if episode.success else "other"].append(
            episode_result(episode, limits, mpc))
    out = {"policy": label, "noise_std": env.config.observation.noise_std, "episodes": args.episodes,
           "seed": args.seed}
    for outcome, results in split.items():
        if results:
            metrics = aggregate(results, 0.0)
            out[outcome] = {"episodes": len(results),
                            **{k: metrics[k] for k in FIGURES if k in metrics}}
    print(json.dumps(out, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps({**out, "provenance": provenance()}, indent=2)
                                   + "\n")


if __name__ == "__main__":
    main()
