"""hrl-mujoco: a MuJoCo testbed for hierarchical RL trajectory planning (urban lane change).

Importing the package registers the environments ``hrl_mujoco/LaneChange-v0`` (MultiDiscrete
[2, 3]: option, choice), ``hrl_mujoco/LaneChangeFlat-v0`` (Discrete 6) and
``hrl_mujoco/CommonRoad-v0`` (a CommonRoad scenario file, MultiDiscrete [3, 3]). It imports neither
MuJoCo nor torch and loads no OpenGL library: rendering picks its backend when something is
rendered (hrl_mujoco/envs/rendering.py).

It holds torch's oneDNN kernels to AVX2 (hrl_mujoco/base/kernels.py: one seed, one training curve
on every x86-64 machine with AVX2) unless ``HRL_MUJOCO_NATIVE_KERNELS=1`` is set or the caller
set ``ONEDNN_MAX_CPU_ISA`` itself: import hrl_mujoco before running torch operations.
"""

from hrl_mujoco.base.kernels import pin_kernels

pin_kernels()  # before anything below can reach torch

from importlib.metadata import PackageNotFoundError, version

import gymnasium as gym

from hrl_mujoco.envs.config import ScenarioConfig

try:
    __version__ = version("hrl-mujoco")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"

ENV_ID = "hrl_mujoco/LaneChange-v0"
FLAT_ENV_ID = "hrl_mujoco/LaneChangeFlat-v0"
COMMONROAD_ENV_ID = "hrl_mujoco/CommonRoad-v0"

# gym.make wraps each in Gymnasium's passive env checker (its warnings reach the user);
# gym.make(..., disable_env_checker=True) leaves it out.
if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="hrl_mujoco.envs.lane_change:LaneChangeEnv",
                 vector_entry_point="hrl_mujoco.envs.vector:make_vector_env")
if FLAT_ENV_ID not in gym.registry:
    gym.register(FLAT_ENV_ID, entry_point="hrl_mujoco.envs.lane_change:LaneChangeFlatEnv",
                 vector_entry_point="hrl_mujoco.envs.vector:make_flat_vector_env")

if COMMONROAD_ENV_ID not in gym.registry:
    gym.register(COMMONROAD_ENV_ID, entry_point="hrl_mujoco.envs.commonroad.env:CommonRoadEnv")

__all__ = ["COMMONROAD_ENV_ID", "ENV_ID", "FLAT_ENV_ID", "ScenarioConfig", "__version__",
           "pin_kernels"]
