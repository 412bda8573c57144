"""How a training episode acts (``ExplorationPolicy``: the warm-start policy, else
epsilon-greedy) and what it leaves for the replay (``collect_episode``); the training loop
(hrl_mujoco/agent/training.py) and its rollout workers (parallel_rollouts.py) both play their
episodes with them."""

from __future__ import annotations

from typing import Any

import numpy as np

from hrl_mujoco.agent.training_config import TrainConfig
from hrl_mujoco.envs.config import ScenarioConfig


class ExplorationPolicy:
    """How a training episode acts: the warm-start policy in the warm start (where the method
    has one), else epsilon-greedy at both levels with ``agent`` and the draws of ``rng``;
    epsilon decays per step if scheduled so. ``env_config``: the env's config (a
    direct-control primitive's length)."""

    def __init__(self, a: TrainConfig, env_config: ScenarioConfig, agent: Any, warm_policy: Any,
                 rng: np.random.Generator, epsilon: float, history: Any, warm: bool):
        self.args, self.agent, self.warm_policy, self.rng = a, agent, warm_policy, rng
        self.warm, self.history, self.epsilon = warm, history, epsilon
        # A direct-control primitive is held for direct_hold_time; a waypoint step's length
        # is only known afterwards, so it counts as the nominal exploration_seconds.
        cfg = env_config
        nominal = cfg.control.direct_hold_time if cfg.control.mode == "direct" else a.exploration_seconds
        self._exponent = nominal / a.exploration_seconds

    def reset(self) -> None:
        self.history.clear()
        self.warm_policy.reset()  # a rule may keep state (the direct rule's estimate)

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        a = self.args
        history = self.history.observe(obs)
        if self.warm:
            return self.warm_policy(obs)
        explore = (self.epsilon if self._exponent == 1.0
                   else 1.0 - (1.0 - self.epsilon) ** self._exponent)
        action = self.agent.act(history, explore, self.rng)
        if a.epsilon_schedule == "step":
            self.epsilon = max(a.epsilon_min, self.epsilon * a.epsilon_decay)
        return action


def collect_episode(env: Any, policy: Any, seed: int) -> tuple[list[np.ndarray], Any]:
    """One training episode of ``policy`` in ``env`` (env seed ``seed``): its transitions as
    the replay's columns (obs, next obs, option, choice, option reward, planner reward,
    terminated, step duration) and its record (hrl_mujoco/envs/rollout.py's Episode)."""
    from hrl_mujoco.envs.rollout import rollout

    steps: list[tuple[np.ndarray, np.ndarray, int, int, float, float, float, float]] = []

    def record(obs, action, next_obs, reward, terminated, truncated, info) -> None:
        steps.append((obs, next_obs, action[0], action[1], info["reward_option"],
                      info["reward_planner"], float(terminated), info["step_duration"]))

    result = next(rollout(env, policy, [seed], on_step=record))
    return [np.array(column) for column in zip(*steps)], result
