"""The slot rule's figures with the libraries of the interpreter that runs this: for slot-pid and
slot-mpc, each episode's return on seeds 0-19 and evaluate's detailed figures over the same 20
episodes (but the timings), written to OUT with the provenance record (the libraries, Python, the machine).
Needs no torch, so it runs in venvs that lack it. Run from the repository root:

    python results/reproducibility/slot_rule_figures.py results/reproducibility/libraries/NAME.json

docs/reproducibility.md's table (``hrl-mujoco report``) compares each file of libraries/ with
``pinned.json``, made with constraints.txt's versions on Python 3.11.
"""

import json
import math
import sys
from pathlib import Path

from hrl_mujoco.agent.policies import load_policy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.studies.evaluation import evaluate_policy

SEEDS = list(range(20))

if len(sys.argv) != 2:
    sys.exit("usage: python results/reproducibility/slot_rule_figures.py OUT.json")
out = Path(sys.argv[1])
if not out.parent.is_dir():
    sys.exit(f"error: folder {out.parent} does not exist; create it first")
begin(" ".join(["python", *sys.argv]))
record = {"seeds": SEEDS}
for method in ("slot-pid", "slot-mpc"):
    _, policy, config = load_policy(method, ScenarioConfig())
    returns = [e.total_reward for e in rollout(LaneChangeEnv(config=config), policy, SEEDS)]
    metrics = evaluate_policy(method, len(SEEDS), SEEDS[0], ScenarioConfig(), progress=False)
    # Every float figure but the timings (wall time, the MPC's solve times).
    figures = {k: v for k, v in metrics.items()
               if isinstance(v, float) and math.isfinite(v) and k != "wall_seconds"
               and not k.startswith("mpc_solve")}
    record[method] = {"returns": returns, "figures": figures}
record["provenance"] = provenance()
out.write_text(json.dumps(record, indent=1) + "\n")
print(out)
