"""Each slot-pid episode's return on seeds 0-19, with the MuJoCo this interpreter has, written to
results/reproducibility/mujoco_4.1.0/returns_mujoco_<version>.json (run from the repository
root: ``python results/reproducibility/episode_returns.py``)."""

import json
import sys
from pathlib import Path

import mujoco

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout

begin("python results/reproducibility/episode_returns.py")
env = LaneChangeEnv()
episodes = rollout(env, SlotPolicy(env.config), list(range(20)))
out = Path(__file__).parent / "mujoco_4.1.0" / f"returns_mujoco_{mujoco.__version__}.json"
out.write_text(json.dumps({"seeds": list(range(20)),
                           "returns": [repr(e.total_reward) for e in episodes],
                           "provenance": provenance()}, indent=1) + "\n")
print(out)
sys.exit(0)
