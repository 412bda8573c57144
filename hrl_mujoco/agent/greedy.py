"""The greedy policy of a trained run: its online networks, acting with epsilon 0."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from hrl_mujoco.agent.checkpoint import checkpoint_file, load_checkpoint
from hrl_mujoco.agent.dqn import N_OPTIONS, DQNConfig, HierarchicalDDQN, make_agent
from hrl_mujoco.agent.history import History
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs.config import fields_before


class CheckpointPolicy:
    """The greedy policy of a checkpoint: keeps its own history; reset() clears it.

    ``env_overrides`` are the scenario fields the run trained with (noise_std, control, gains):
    evaluate it in the same scenario unless asked otherwise.
    """

    def __init__(self, agent: HierarchicalDDQN, meta: dict[str, Any]):
        self.agent = agent
        self.meta = meta
        self.method: str = meta["method"]
        self.noise_std: float = meta["noise_std"]
        self.env_overrides: dict[str, Any] = dict(meta["env_overrides"])
        self.history = History(meta["history"])
        self.obs_size: int = int(meta["obs_size"])
        self._rng = np.random.default_rng(0)  # unused at epsilon 0; act() wants one

    def reset(self) -> None:
        self.history.clear()

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        return self.agent.act(self._observe(obs), 0.0, self._rng)

    def ranked(self, obs: np.ndarray) -> list[tuple[int, int]]:
        """Instead of a call: every action, the greedy one first (agent/safety_layer.py)."""
        return self.agent.ranked(self._observe(obs))

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        if len(obs) != self.obs_size:
            raise UserError(f"the {self.method} policy expects observations of size "
                            f"{self.obs_size}, the environment gives {len(obs)} (run it in the "
                            f"scenario it was trained in: observe_pose)")
        return self.history.observe(obs)


def load_checkpoint_policy(path: str | os.PathLike, method: str | None = None,
                           obs_size: int | None = None) -> CheckpointPolicy:
    """A run folder (or its checkpoint.pt) -> its greedy policy. Bad input: one UserError.

    ``method``, ``obs_size``: what the caller needs it to be. Only the networks are built (no
    optimiser): acting needs nothing else."""
    ckpt = load_checkpoint(path, method=method, obs_size=obs_size)
    file = checkpoint_file(path)
    try:
        net = ckpt["network"]
        cfg = DQNConfig(lstm_size=int(net["lstm_size"]),
                        hidden=tuple(int(h) for h in net["hidden"]))
        agent = make_agent(bool(net["hierarchical"]), np.asarray(ckpt["obs_scale"]),
                           int(ckpt["history"]), cfg, trainable=False,
                           n_options=int(net.get("n_options", N_OPTIONS)))
        agent.load_policy_state({name: level["online"]
                                 for name, level in ckpt["agent"]["levels"].items()})
        meta = {k: ckpt[k] for k in ("method", "noise_std", "env_overrides", "history",
                                     "episode", "args", "obs_size")}
        meta["scenario_files"] = list(ckpt.get("scenario_files") or [])
        # A run recorded before a default changed keeps the value it trained with.
        meta["env_overrides"] = {**fields_before(ckpt.get("scenario")), **meta["env_overrides"]}
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserError(f"{file} does not match its method {ckpt['method']}: "
                        f"{reason[:160]}") from None
    for level in agent.levels.values():
        level.online.eval()
    return CheckpointPolicy(agent, meta)
