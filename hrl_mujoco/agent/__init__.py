"""The learning agents: Q-networks (Fig. 2), episodic replay, Double DQN at two levels, methods.

The training loop that uses them (Algorithm 1) is ``hrl_mujoco/training.py``.
"""

from hrl_mujoco.agent.dqn import (
    DQNConfig,
    FlatDDQN,
    HierarchicalDDQN,
    double_dqn_target,
    make_agent,
)
from hrl_mujoco.agent.methods import METHODS, MethodSpec
from hrl_mujoco.agent.networks import QNetwork
from hrl_mujoco.agent.replay import EpisodicReplayBuffer, ReplaySamples

__all__ = [
    "METHODS",
    "DQNConfig",
    "EpisodicReplayBuffer",
    "FlatDDQN",
    "HierarchicalDDQN",
    "MethodSpec",
    "QNetwork",
    "ReplaySamples",
    "double_dqn_target",
    "make_agent",
]
