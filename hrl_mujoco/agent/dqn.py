"""Double DQN (paper eq. 1) at two levels (eqs. 2-3), and its flat one-level variant.

Every level has an online and a target network. The target's action is chosen by the online
network and valued by the target network (van Hasselt et al. 2016), which is what makes it Double
DQN; the authors' code valued it with the online network itself. The option reward trains the
options network and the planner reward trains the planner network.

Options last one environment step here (one waypoint each), so eq. 2's sum holds one reward.
The planner's next value is taken under the option the online options network would pick in the
next state: the option the greedy policy would actually follow there.

With ``demo_margin`` > 0 an update also learns from demonstrations as DQfD does (Hester et al.
2018): the last ``n_demo`` rows of a batch are warm-start transitions of the rule, and on them a
large-margin loss ``max_a [Q(s, a) + margin * (a != a_E)] - Q(s, a_E)`` asks the rule's action
a_E to be valued at least ``margin`` above every other one. The TD loss alone values only the
actions the replay holds, and a greedy policy then follows whichever unseen action is
overestimated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from hrl_mujoco.agent.networks import QNetwork
from hrl_mujoco.agent.replay import ReplaySamples
from hrl_mujoco.base.triton_guard import load_triton_isolated

N_OPTIONS, N_CHOICES = 2, 3


def double_dqn_target(reward: torch.Tensor, terminated: torch.Tensor,
                      gamma: float | torch.Tensor, q_next_online: torch.Tensor,
                      q_next_target: torch.Tensor) -> torch.Tensor:
    """Y = r + gamma * (1 - done) * Q_target(s', argmax_a Q_online(s', a)), per row (gamma a
    number or one per row)."""
    best = q_next_online.argmax(dim=1, keepdim=True)
    return reward + gamma * (1.0 - terminated) * q_next_target.gather(1, best).squeeze(1)


def margin_loss(q: torch.Tensor, expert: torch.Tensor, margin: float) -> torch.Tensor:
    """DQfD's large-margin loss, mean over rows: max_a [Q(s, a) + margin * (a != a_E)] -
    Q(s, a_E); zero once the expert's action leads every other one by ``margin``."""
    penalty = torch.full_like(q, margin).scatter(1, expert[:, None], 0.0)
    return ((q + penalty).max(dim=1).values - q.gather(1, expert[:, None]).squeeze(1)).mean()


def step_discount(gamma_per_second: float, duration: torch.Tensor) -> torch.Tensor:
    """The discount of steps that took ``duration`` seconds of simulated time: a step of the
    PID methods lasts seconds, a direct-control primitive 0.5 s, and a discount per decision
    would mean something else for each."""
    return torch.pow(torch.tensor(gamma_per_second, dtype=duration.dtype), duration)


@dataclass(frozen=True)
class DQNConfig:
    """The learning settings the agents need (a subset of training.TrainArgs)."""

    gamma: float = 0.9394  # per second of simulated time (0.8 per mean PID decision of 3.57 s)
    learning_rate: float = 2.5e-4
    lstm_size: int = 64
    hidden: tuple[int, ...] = (64, 64)
    reward_scale: float = 100.0
    max_grad_norm: float = 10.0
    target_update_every: int = 100
    tau: float = 1.0
    demo_margin: float = 0.0  # DQfD margin in Q's units (reward / reward_scale); 0: no margin loss


class Level:
    """One Q-function: online network, target network, optimiser (None for a policy that only
    acts: no optimiser is built for it)."""

    def __init__(self, net: QNetwork, target: QNetwork, cfg: DQNConfig, trainable: bool = True):
        self.online, self.target = net, target
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self.optimizer = None
        if trainable:
            load_triton_isolated()  # torch's optimizer imports triton: keep its LLVM apart
            self.optimizer = torch.optim.RMSprop(self.online.parameters(), lr=cfg.learning_rate)
        self.max_grad_norm = cfg.max_grad_norm

    def step(self, loss: torch.Tensor) -> None:
        self.optimizer.zero_grad()
        loss.backward()
        if self.max_grad_norm > 0:
            nn.utils.clip_grad_norm_(self.online.parameters(), self.max_grad_norm)
        self.optimizer.step()

    @torch.no_grad()
    def sync(self, tau: float) -> None:
        """target <- tau * online + (1 - tau) * target (tau = 1: a hard copy)."""
        for t, o in zip(self.target.parameters(), self.online.parameters()):
            t.mul_(1.0 - tau).add_(o, alpha=tau)

    def state_dict(self) -> dict[str, Any]:
        return {"online": self.online.state_dict(), "target": self.target.state_dict(),
                "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])


def _one_hot(index: torch.Tensor, n: int) -> torch.Tensor:
    return F.one_hot(index, n).to(torch.float32)


class HierarchicalDDQN:
    """Options network Q^o(h) over ``n_options`` options (2 in the lane-change env, 3 on
    CommonRoad scenario files), planner network Q^p(h, o) over 3 choices."""

    hierarchical = True

    def __init__(self, obs_scale: np.ndarray, history: int, cfg: DQNConfig,
                 trainable: bool = True, n_options: int = N_OPTIONS):
        self.cfg, self.n_options = cfg, n_options

        def level(n_values: int, cond: int) -> Level:
            def net() -> QNetwork:
                return QNetwork(obs_scale, history, n_values, cond, cfg.lstm_size, cfg.hidden)

            return Level(net(), net(), cfg, trainable)

        self.levels = {"options": level(n_options, 0), "planner": level(N_CHOICES, n_options)}
        self.updates = 0

    @torch.no_grad()
    def act(self, history: np.ndarray, epsilon: float, rng: np.random.Generator
            ) -> tuple[int, int]:
        """Epsilon-greedy at both levels (Algorithm 1, lines 9-10); epsilon 0 is greedy."""
        h = torch.from_numpy(history).unsqueeze(0)
        if rng.random() < epsilon:
            option = int(rng.integers(self.n_options))
        else:
            option = int(self.levels["options"].online(h).argmax(1))
        if rng.random() < epsilon:
            choice = int(rng.integers(N_CHOICES))
        else:
            g = _one_hot(torch.tensor([option]), self.n_options)
            choice = int(self.levels["planner"].online(h, g).argmax(1))
        return option, choice

    @torch.no_grad()
    def ranked(self, history: np.ndarray) -> list[tuple[int, int]]:
        """Every (option, choice), the greedy one first: the options by their value, and
        within each option its choices by theirs."""
        h = torch.from_numpy(history).unsqueeze(0)
        options = self.levels["options"].online(h)[0].argsort(descending=True, stable=True)
        ranked = []
        for option in options.tolist():
            g = _one_hot(torch.tensor([option]), self.n_options)
            choices = self.levels["planner"].online(h, g)[0].argsort(descending=True,
                                                                     stable=True)
            ranked += [(int(option), int(c)) for c in choices.tolist()]
        return ranked

    def update(self, batch: ReplaySamples, n_demo: int = 0) -> dict[str, float]:
        """One gradient step per level on ``batch``; its last ``n_demo`` rows are
        demonstrations, which also get the margin loss."""
        cfg, options, planner = self.cfg, self.levels["options"], self.levels["planner"]
        h, h_next, done = batch.history, batch.next_history, batch.terminated
        gamma = step_discount(cfg.gamma, batch.duration)
        # Options level: eq. 1 with the option reward.
        with torch.no_grad():
            q_next_online = options.online(h_next)
            y_option = double_dqn_target(batch.reward_option / cfg.reward_scale, done, gamma,
                                         q_next_online, options.target(h_next))
        q_options = options.online(h)
        q_option = q_options.gather(1, batch.option[:, None]).squeeze(1)
        loss_option = F.mse_loss(q_option, y_option)
        margin_option = self._margin(q_options, batch.option, n_demo)
        options.step(loss_option + margin_option)
        # Planner level: eq. 1 with the planner reward, conditioned on the option taken now and
        # on the online network's greedy option in the next state.
        with torch.no_grad():
            g_next = _one_hot(q_next_online.argmax(1), self.n_options)
            y_planner = double_dqn_target(batch.reward_planner / cfg.reward_scale, done,
                                          gamma, planner.online(h_next, g_next),
                                          planner.target(h_next, g_next))
        g = _one_hot(batch.option, self.n_options)
        q_choices = planner.online(h, g)
        q_planner = q_choices.gather(1, batch.choice[:, None]).squeeze(1)
        loss_planner = F.mse_loss(q_planner, y_planner)
        margin_planner = self._margin(q_choices, batch.choice, n_demo)
        planner.step(loss_planner + margin_planner)
        self._after_update()
        return {"option_td_loss": loss_option.item(), "planner_td_loss": loss_planner.item(),
                "option_q_values": q_option.mean().item(),
                "planner_q_values": q_planner.mean().item(),
                "option_margin_loss": margin_option.item(),
                "planner_margin_loss": margin_planner.item()}

    def _margin(self, q: torch.Tensor, action: torch.Tensor, n_demo: int) -> torch.Tensor:
        """The margin loss on the batch's last ``n_demo`` rows (0 without demonstrations)."""
        if n_demo == 0 or self.cfg.demo_margin == 0.0:
            return q.new_zeros(())
        return margin_loss(q[-n_demo:], action[-n_demo:], self.cfg.demo_margin)

    def _after_update(self) -> None:
        self.updates += 1
        if self.updates % self.cfg.target_update_every == 0:
            for level in self.levels.values():
                level.sync(self.cfg.tau)

    def state_dict(self) -> dict[str, Any]:
        return {"levels": {name: level.state_dict() for name, level in self.levels.items()},
                "updates": self.updates}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if set(state["levels"]) != set(self.levels):
            raise ValueError(f"networks {sorted(state['levels'])} != {sorted(self.levels)}")
        for name, level in self.levels.items():
            level.load_state_dict(state["levels"][name])
        self.updates = int(state["updates"])

    def load_policy_state(self, state: dict[str, Any]) -> None:
        if set(state) != set(self.levels):
            raise ValueError(f"networks {sorted(state)} != {sorted(self.levels)}")
        for name, level in self.levels.items():
            level.online.load_state_dict(state[name])


class FlatDDQN(HierarchicalDDQN):
    """One network over the n_options x 3 (option, choice) pairs (6 in the lane-change env),
    trained on the summed reward (ddqn-pid)."""

    hierarchical = False

    def __init__(self, obs_scale: np.ndarray, history: int, cfg: DQNConfig,
                 trainable: bool = True, n_options: int = N_OPTIONS):
        self.cfg, self.n_options = cfg, n_options
        n = n_options * N_CHOICES

        def net() -> QNetwork:
            return QNetwork(obs_scale, history, n, 0, cfg.lstm_size, cfg.hidden)

        self.levels = {"flat": Level(net(), net(), cfg, trainable)}
        self.updates = 0

    @torch.no_grad()
    def act(self, history: np.ndarray, epsilon: float, rng: np.random.Generator
            ) -> tuple[int, int]:
        if rng.random() < epsilon:
            action = int(rng.integers(self.n_options * N_CHOICES))
        else:
            action = int(self.levels["flat"].online(torch.from_numpy(history)[None]).argmax(1))
        return divmod(action, N_CHOICES)

    @torch.no_grad()
    def ranked(self, history: np.ndarray) -> list[tuple[int, int]]:
        q = self.levels["flat"].online(torch.from_numpy(history)[None])[0]
        return [divmod(int(a), N_CHOICES) for a in q.argsort(descending=True, stable=True)]

    def update(self, batch: ReplaySamples, n_demo: int = 0) -> dict[str, float]:
        cfg, flat = self.cfg, self.levels["flat"]
        reward = (batch.reward_option + batch.reward_planner) / cfg.reward_scale
        with torch.no_grad():
            y = double_dqn_target(reward, batch.terminated,
                                  step_discount(cfg.gamma, batch.duration),
                                  flat.online(batch.next_history), flat.target(batch.next_history))
        action = batch.option * N_CHOICES + batch.choice
        q_all = flat.online(batch.history)
        q = q_all.gather(1, action[:, None]).squeeze(1)
        loss = F.mse_loss(q, y)
        margin = self._margin(q_all, action, n_demo)
        flat.step(loss + margin)
        self._after_update()
        return {"td_loss": loss.item(), "q_values": q.mean().item(),
                "margin_loss": margin.item()}


def make_agent(hierarchical: bool, obs_scale: np.ndarray, history: int, cfg: DQNConfig,
               trainable: bool = True, n_options: int = N_OPTIONS) -> HierarchicalDDQN:
    return (HierarchicalDDQN if hierarchical else FlatDDQN)(obs_scale, history, cfg, trainable,
                                                            n_options)


def parse_hidden(text: str) -> tuple[int, ...]:
    """'64,64' -> (64, 64); '' -> () (no hidden layer)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    sizes = tuple(int(p) for p in parts)
    if any(s <= 0 for s in sizes):
        raise ValueError(text)
    return sizes


__all__: Sequence[str] = ("DQNConfig", "FlatDDQN", "HierarchicalDDQN", "Level",
                          "double_dqn_target", "make_agent", "margin_loss", "parse_hidden")
