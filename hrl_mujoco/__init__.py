"""hrl-mujoco: a MuJoCo testbed for hierarchical RL trajectory planning (urban lane change).

Importing the package registers the environments ``hrl_mujoco/LaneChange-v0`` (MultiDiscrete
[2, 3]: option, choice) and ``hrl_mujoco/LaneChangeFlat-v0`` (Discrete 6).
"""

import os

# Headless rendering by default; a user's own MUJOCO_GL setting wins (remembered here, so the
# render command knows whether to probe for a working backend).
USER_MUJOCO_GL = os.environ.get("MUJOCO_GL")
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym

from hrl_mujoco.config import ScenarioConfig

ENV_ID = "hrl_mujoco/LaneChange-v0"
FLAT_ENV_ID = "hrl_mujoco/LaneChangeFlat-v0"

if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="hrl_mujoco.env:LaneChangeEnv", disable_env_checker=True)
if FLAT_ENV_ID not in gym.registry:
    gym.register(FLAT_ENV_ID, entry_point="hrl_mujoco.env:LaneChangeFlatEnv",
                 disable_env_checker=True)

__all__ = ["ENV_ID", "FLAT_ENV_ID", "ScenarioConfig"]
