"""Q-networks of the paper's Fig. 2: a history of observations -> one value per action.

The options network reads the history alone; the planner network also reads the chosen option,
one-hot, concatenated to every step of the history. With ``lstm_size > 0`` the (normalised)
history goes through an LSTM (tanh) and its last output feeds the fully-connected ReLU layers;
with ``lstm_size == 0`` (``hddqn-pid``) the history is flattened straight into them. The last
layer is linear: the action values.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn


class QNetwork(nn.Module):
    def __init__(self, obs_scale: np.ndarray, history: int, n_values: int, cond_size: int = 0,
                 lstm_size: int = 64, hidden: Sequence[int] = (64, 64)):
        super().__init__()
        obs_size = len(obs_scale)
        self.history, self.cond_size, self.n_values = history, cond_size, n_values
        # A buffer, not a constant: it travels in the state dict, so a checkpoint carries the
        # normalisation it was trained with.
        self.register_buffer("input_scale", torch.as_tensor(np.asarray(obs_scale),
                                                            dtype=torch.float32))
        step_size = obs_size + cond_size
        if lstm_size > 0:
            self.lstm: nn.LSTM | None = nn.LSTM(step_size, lstm_size, batch_first=True)
            features = lstm_size
        else:
            self.lstm = None
            features = history * step_size
        layers: list[nn.Module] = []
        for width in hidden:
            layers += [nn.Linear(features, width), nn.ReLU()]
            features = width
        layers.append(nn.Linear(features, n_values))
        self.head = nn.Sequential(*layers)

    def forward(self, history: torch.Tensor, cond: torch.Tensor | None = None) -> torch.Tensor:
        """history (B, H, obs) raw observations, cond (B, cond_size) or None -> (B, n_values)."""
        x = history / self.input_scale
        if self.cond_size:
            assert cond is not None and cond.shape == (x.shape[0], self.cond_size)
            x = torch.cat([x, cond.unsqueeze(1).expand(-1, x.shape[1], -1)], dim=2)
        if self.lstm is not None:
            x = self.lstm(x)[0][:, -1]  # the output after the newest step
        else:
            x = x.flatten(1)
        return self.head(x)
