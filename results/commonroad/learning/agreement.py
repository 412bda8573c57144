"""How often a trained agent with the planner's proposals as actions (``train --actions
proposals``) chooses what its demonstrator would in the same state, on the test files.

    python results/commonroad/learning/agreement.py --checkpoint RUN --files TEST_FILES \
        --out results/commonroad/learning/agreement_seed_S.json

Each file is driven once by the agent's greedy policy (seed 0, MuJoCo, replay traffic, the
run's config); at every decision the demonstrator (agent/proposal_actions.py's
planner_action: the planner choosing among the same nine proposals with its forecast) is
asked too, and its answer is only recorded. Written: per file the decisions, the agreeing
ones, the time of the first disagreement and the agent's ending; over all decisions the
agreement and the table of (agent's, demonstrator's) actions.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections import Counter
from pathlib import Path

from hrl_mujoco.agent.policies import load_policy
from hrl_mujoco.agent.proposal_actions import (
    CHOICES,
    LANES,
    ProposalPolicy,
    planner_action,
    proposal_step,
)
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig


def drive_file(file: str, policy: ProposalPolicy, config: ScenarioConfig) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=file, config=config)
    obs, _ = env.reset(seed=0)
    policy.reset()
    pairs, first = [], None
    while True:
        action = tuple(int(x) for x in policy.policy(obs))
        demo = planner_action(env)
        if action != demo and first is None:
            first = env.physics.time
        pairs.append((action, demo))
        obs, _, terminated, truncated, _ = env.drive(proposal_step(env, *action))
        if terminated or truncated:
            break
    return {"file": Path(file).name, "decisions": len(pairs),
            "agree": sum(a == d for a, d in pairs), "first_disagreement_s": first,
            "termination": env.termination, "pairs": pairs}


def name(action: tuple[int, int]) -> str:
    return f"{LANES[action[0]]}, {CHOICES[action[1]]}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--files", required=True, help="comma-separated scenario files")
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    label, policy, config = load_policy(a.checkpoint, ScenarioConfig(), scenario_files=True)
    if not isinstance(policy, ProposalPolicy):
        raise SystemExit(f"{a.checkpoint} was not trained with --actions proposals")
    files = [drive_file(f, policy, config) for f in a.files.split(",")]
    table = Counter((name(p[0]), name(p[1])) for f in files for p in f["pairs"])
    decisions = sum(f["decisions"] for f in files)
    agree = sum(f["agree"] for f in files)
    out = {"policy": label, "files": [{k: v for k, v in f.items() if k != "pairs"}
                                      for f in files],
           "decisions": decisions, "agree": agree, "agreement": agree / max(decisions, 1),
           "pairs": [{"agent": k[0], "demonstrator": k[1], "decisions": n}
                     for k, n in table.most_common()],
           "provenance": provenance()}
    Path(a.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"{label}: {agree} of {decisions} decisions ({100.0 * out['agreement']:.1f}%) are "
          f"the demonstrator's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
