"""The learning agents: Q-networks (Fig. 2), episodic replay, Double DQN at two levels, the
observation history, checkpoints and the greedy policy of a trained run.

The training loop that uses them (Algorithm 1) is ``hrl_mujoco/agent/training.py``; the methods
they make up are listed in ``hrl_mujoco/agent/methods.py``.
"""

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hrl_mujoco.agent.dqn import (
        DQNConfig,
        FlatDDQN,
        HierarchicalDDQN,
        double_dqn_target,
        make_agent,
    )
    from hrl_mujoco.agent.history import History
    from hrl_mujoco.agent.networks import QNetwork
    from hrl_mujoco.agent.replay import EpisodicReplayBuffer, ReplaySamples

# Loaded on first use: these modules import torch, which the verbs without a network never need.
_HOME = {"DQNConfig": "dqn", "FlatDDQN": "dqn", "HierarchicalDDQN": "dqn",
         "double_dqn_target": "dqn", "make_agent": "dqn", "History": "history",
         "QNetwork": "networks", "EpisodicReplayBuffer": "replay", "ReplaySamples": "replay"}


def __getattr__(name: str):
    if name in _HOME:
        return getattr(import_module(f"hrl_mujoco.agent.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "DQNConfig",
    "EpisodicReplayBuffer",
    "FlatDDQN",
    "HierarchicalDDQN",
    "History",
    "QNetwork",
    "ReplaySamples",
    "double_dqn_target",
    "make_agent",
]
