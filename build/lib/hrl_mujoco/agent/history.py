"""The observation history the networks read (the paper's Fig. 2: the last few steps)."""

from __future__ import annotations

import numpy as np


class History:
    """The last ``length`` observations, oldest first; an episode starts with its first repeated."""

    def __init__(self, length: int):
        self.length = length
        self.steps: np.ndarray | None = None

    def reset(self, obs: np.ndarray) -> None:
        self.steps = np.repeat(np.asarray(obs, dtype=np.float32)[None], self.length, axis=0)

    def push(self, obs: np.ndarray) -> None:
        assert self.steps is not None
        self.steps = np.concatenate([self.steps[1:], np.asarray(obs, dtype=np.float32)[None]])

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """Add the newest observation (the first of an episode after ``clear``); the history."""
        if self.steps is None:
            self.reset(obs)
        else:
            self.push(obs)
        return self.steps

    def clear(self) -> None:
        self.steps = None
