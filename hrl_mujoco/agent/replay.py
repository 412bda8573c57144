"""Episodic replay with bootstrapped random updates (DRQN, Hausknecht & Stone 2015).

Transitions live in preallocated ring arrays (Stable-Baselines3 style) and are added one whole
episode at a time, so every stored episode is contiguous in ring order. When the ring is full the
oldest episodes are dropped whole, never in part: the capacity bounds the number of stored
transitions. A sample draws ``batch`` episodes at random, then one step ``t`` at random inside
each, and returns the step's history window ``h_t = (o_{t-H+1} .. o_t)`` and the next one
``h_{t+1}``; steps before the episode's start repeat its first observation, as the agent's own
history does at the start of an episode.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch


class ReplaySamples(NamedTuple):
    history: torch.Tensor  # (B, H, obs) float32, h_t
    option: torch.Tensor  # (B,) int64
    choice: torch.Tensor  # (B,) int64
    reward_option: torch.Tensor  # (B,) float32
    reward_planner: torch.Tensor  # (B,) float32
    next_history: torch.Tensor  # (B, H, obs) float32, h_{t+1}
    terminated: torch.Tensor  # (B,) float32; 1 = s_{t+1} terminal (a time-limit end is not)
    duration: torch.Tensor  # (B,) float32, s of simulated time the step took (for the discount)


def concat_samples(first: ReplaySamples, second: ReplaySamples) -> ReplaySamples:
    """One batch of both: ``first``'s rows, then ``second``'s."""
    return ReplaySamples(*(torch.cat(pair) for pair in zip(first, second)))


class EpisodicReplayBuffer:
    ARRAYS = ("obs", "next_obs", "option", "choice", "reward_option", "reward_planner",
              "terminated", "duration")

    def __init__(self, capacity: int, obs_size: int, history: int):
        if capacity <= 0 or history <= 0:
            raise ValueError("capacity and history must be > 0")
        self.capacity, self.obs_size, self.history = capacity, obs_size, history
        self.obs = np.zeros((capacity, obs_size), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_size), dtype=np.float32)
        self.option = np.zeros(capacity, dtype=np.int64)
        self.choice = np.zeros(capacity, dtype=np.int64)
        self.reward_option = np.zeros(capacity, dtype=np.float32)
        self.reward_planner = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.duration = np.zeros(capacity, dtype=np.float32)
        self.pos = 0  # next slot to write
        self.size = 0  # transitions stored
        self.episodes: list[tuple[int, int]] = []  # (start slot, length), oldest first
        self._table: np.ndarray | None = None  # self.episodes as an array, rebuilt after adds

    def __len__(self) -> int:
        return self.size

    @property
    def num_episodes(self) -> int:
        return len(self.episodes)

    def add_episode(self, obs: np.ndarray, next_obs: np.ndarray, option: np.ndarray,
                    choice: np.ndarray, reward_option: np.ndarray, reward_planner: np.ndarray,
                    terminated: np.ndarray, duration: np.ndarray) -> None:
        n = len(obs)
        if not 0 < n <= self.capacity:
            raise ValueError(f"episode of {n} steps does not fit a buffer of {self.capacity}")
        while self.capacity - self.size < n:  # free room by dropping the oldest episodes
            self.size -= self.episodes.pop(0)[1]
        slots = (self.pos + np.arange(n)) % self.capacity
        for name, values in zip(self.ARRAYS, (obs, next_obs, option, choice, reward_option,
                                              reward_planner, terminated, duration)):
            getattr(self, name)[slots] = values
        self.episodes.append((self.pos, n))
        self._table = None
        self.pos = (self.pos + n) % self.capacity
        self.size += n

    def sample(self, batch: int, rng: np.random.Generator) -> ReplaySamples:
        if not self.episodes:
            raise ValueError("cannot sample from an empty buffer")
        if self._table is None:
            self._table = np.asarray(self.episodes, dtype=np.int64)
        table = self._table
        pick = table[rng.integers(len(table), size=batch)]
        start, length = pick[:, 0], pick[:, 1]
        t = (rng.random(batch) * length).astype(np.int64)  # a step inside each episode
        slot = (start + t) % self.capacity
        # Window steps t-H+1 .. t, clamped at the episode's first step (start padding).
        offsets = np.arange(-self.history + 1, 1)
        steps = np.maximum(t[:, None] + offsets[None, :], 0)
        history = self.obs[(start[:, None] + steps) % self.capacity]
        # h_{t+1}: steps t-H+2 .. t from obs, then o_{t+1} = next_obs[t].
        next_history = np.concatenate([history[:, 1:], self.next_obs[slot][:, None]], axis=1)
        return ReplaySamples(
            history=torch.from_numpy(history),
            option=torch.from_numpy(self.option[slot]),
            choice=torch.from_numpy(self.choice[slot]),
            reward_option=torch.from_numpy(self.reward_option[slot]),
            reward_planner=torch.from_numpy(self.reward_planner[slot]),
            next_history=torch.from_numpy(next_history),
            terminated=torch.from_numpy(self.terminated[slot]),
            duration=torch.from_numpy(self.duration[slot]),
        )

    # --- checkpoints: plain tensors and ints only ------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {name: torch.from_numpy(getattr(self, name).copy())
                                 for name in self.ARRAYS}
        state["episodes"] = torch.tensor(self.episodes, dtype=torch.int64).reshape(-1, 2)
        state.update(capacity=self.capacity, obs_size=self.obs_size, history=self.history,
                     pos=self.pos, size=self.size)
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for key in ("capacity", "obs_size", "history"):
            if state[key] != getattr(self, key):
                raise ValueError(f"replay {key} {state[key]} differs from {getattr(self, key)}")
        for name in self.ARRAYS:
            array = state[name].numpy()
            target = getattr(self, name)
            if array.shape != target.shape or array.dtype != target.dtype:
                raise ValueError(f"replay array '{name}' has shape {array.shape} {array.dtype}")
            target[...] = array
        self.episodes = [(int(s), int(n)) for s, n in state["episodes"].tolist()]
        self._table = None
        self.pos, self.size = int(state["pos"]), int(state["size"])
        if self.size != sum(n for _, n in self.episodes) or not 0 <= self.pos < self.capacity:
            raise ValueError("replay bookkeeping is inconsistent")
