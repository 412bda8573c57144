"""The settings of one training run (``TrainConfig``: what ``hrl-mujoco train``'s flags are,
beside the scenario flags) and what follows from them alone: their checks, the Double DQN
settings, each training episode's env seed and drawn conditions, the scenario fields the method
sets, and the settings as a run's files record them. The loop that uses them is
hrl_mujoco/agent/training.py (which these names are importable from too).

Defaults that are ours, by measurement (2000 episodes; greedy evaluation on 200 held-out seeds;
a 2-core machine shared with other work, so timings are noisy):
- networks LSTM(64) + FC 64,64: one update of both levels costs about 6.5 ms on one thread,
  against 115 ms for the authors' LSTM(512) + 256,64 (about 7,700 updates per run: 15 minutes
  of updates alone, over the 10-minute budget) and 10 ms for LSTM(128) + 128,64, which did no
  better (99% success against 100%, per-episode epsilon).
- epsilon decays by 0.999 per learning episode (0.15 at episode 2000), not per step. Per step
  (floor 0.01 by episode ~1100) the greedy policy reached 96% (LSTM 64), 98.5% (LSTM 128) and
  99.5% (2 updates per step) success; per episode 100% (LSTM 64, seeds 0 and 1) and 99%
  (LSTM 128). The price: the training curve, still exploring, passes 90% running success later
  (episode ~1100-1250 instead of ~400-520).
- reward_scale 100: rewards reach +1000, and at RMSprop's 2.5e-4 unscaled targets learn worse
  (96.5% success with reward_scale 1, against 100%).

torch is imported inside the functions: the command line builds its parser from
``TrainConfig`` without paying for torch's import.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Collection
from typing import Any, Literal

import numpy as np

from hrl_mujoco.agent.methods import METHODS, TRAINED_METHODS, MethodSpec
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.envs.config import CONDITION_FIELDS, ScenarioConfig, flat_name

TRAIN_SEED_BIT = 1 << 31  # set in every training-episode env seed (see episode_seed)
EXPLORATION_KEY = 0xE5B1  # the third word of a worker episode's exploration seed


@dataclasses.dataclass
class TrainConfig:
    """The settings of one training run (the scenario it trains in is passed beside them).
    The command line's ``train`` flags are these fields and the scenario flags."""

    method: Literal["hddqn-pid-lstm", "hddqn-pid", "ddqn-pid", "hddqn", "hddqn-mpc-lstm"] = arg(
        "hddqn-pid-lstm", "method to train")
    randomize: list[str] | None = arg(None, "NAME=LOW:HIGH (repeatable): a condition drawn "
                                            "uniformly per episode, e.g. tyre_friction=0.4:1.0")
    actions: Literal["waypoints", "proposals"] = arg(
        "waypoints", "the agent's actions: the env's waypoints (on scenario files 1 s steps at a "
                     "held speed), or, on scenario files only, the planner's proposals (a lane "
                     "and a speed level under its car-following law, 0.5 s steps; the warm "
                     "start is the planner choosing among them): agent/proposal_actions.py")
    episodes: int = arg(2000, "training episodes, the warm-start episodes included (paper: 2000)")
    seed: int = arg(0, "seed of the weights, exploration, replay draws and episodes (>= 0)")
    out: str | None = arg(None, "run folder: config.json, progress.csv, checkpoint.pt",
                           required=True)
    resume: bool = arg(False, "continue the run in --out from its checkpoint")
    checkpoint_every: int = arg(100, "write the checkpoint every K episodes (and at the end)")
    quiet: bool = arg(False, "no progress bar")
    track: bool = arg(False, "also log to Weights & Biases (offline unless WANDB_MODE says "
                             "otherwise; pip install 'hrl-mujoco[wandb]')")
    # --- hyperparameters ---------------------------------------------------------------------
    warmup_episodes: int = arg(100, "first episodes acted by the slot rule, replay only (paper)")
    gamma: float = arg(0.9394, "discount per second of simulated time: 0.8 per decision of "
                               "the slot rule's mean step, 3.57 s (authors: 0.8 per decision)")
    learning_rate: float = arg(2.5e-4, "RMSprop learning rate (authors)")
    buffer_size: int = arg(10_000, "replay capacity in transitions (authors)")
    batch_size: int = arg(64, "sequences per update (authors)")
    epsilon_start: float = arg(1.0, "exploration rate of the first learning episode (authors)")
    epsilon_decay: float = arg(0.999, "epsilon factor per decay (authors: 0.999)")
    epsilon_schedule: Literal["episode", "step"] = arg(
        "episode", "decay epsilon after every learning episode (ours, measured), or every step")
    epsilon_min: float = arg(0.01, "epsilon floor")
    exploration_seconds: float = arg(3.57, "s: epsilon is the chance of a random decision per "
                                           "this much driving; a decision of nominal length d "
                                           "explores with 1 - (1 - epsilon)^(d / this). 3.57 s "
                                           "is the slot rule's mean waypoint step, so waypoint "
                                           "decisions explore with epsilon itself")
    updates_per_step: float = arg(1.0, "gradient updates per env step collected, run after "
                                       "each episode (fractions carry over)")
    target_update_every: int = arg(100, "updates between target-network syncs")
    tau: float = arg(1.0, "sync: target <- tau * online + (1 - tau) * target (1: hard copy)")
    lstm_size: int = arg(64, "LSTM units, hddqn-pid-lstm only (authors: 512; 64 measured)")
    hidden: str = arg("64,64", "widths of the fully-connected ReLU layers (authors: 256,64)")
    reward_scale: float = arg(100.0, "rewards are divided by this for learning (Q in its units)")
    max_grad_norm: float = arg(10.0, "clip each update's gradient norm to this (0: no clip)")
    threads: int = arg(1, "torch CPU threads (fixed, for reproducible numbers)")
    num_envs: int = arg(1, "episodes played at once, each in a worker process with its own env "
                           "(rounds of N acting with the networks of the round's start; 1: one "
                           "episode at a time, in this process)")
    validate_every: int = arg(0, "with --scenario FOLDER --split train: every K episodes the "
                                 "greedy policy drives each file of the split's validation part "
                                 "once, a row of validation.csv (0: off)")
    # --- learning from the warm-start episodes (DQfD, Hester et al. 2018) ------------------
    demo_margin: float | None = arg(None, "margin in Q's units (reward / reward_scale) by which "
                                          "the rule's action must lead the others on the "
                                          "warm-start episodes, kept in their own replay "
                                          "(DQfD: 0.8; 0: off). Default: the method's "
                                          "(hddqn 0.8, the waypoint methods 0)")
    demo_batch: int = arg(16, "warm-start transitions added to every update's batch when "
                              "demo_margin > 0")
    pretrain_updates: int | None = arg(None, "updates on the warm-start episodes alone before "
                                             "the first learning episode (DQfD's "
                                             "pre-training). Default: the method's (hddqn "
                                             "2000, the waypoint methods 0)")


# Arguments that may change between a run and its --resume without changing its result.
RESUME_FREE = ("episodes", "out", "resume", "checkpoint_every", "quiet", "track")


def episode_seed(seed: int, episode: int) -> int:
    """Env seed of training episode ``episode``: from (seed, episode), in [2^31, 2^32).

    Evaluation uses seeds ``seed + k`` (hrl_mujoco/studies/evaluation.py); any below 2^31 can never be
    a training scenario.
    """
    word = np.random.SeedSequence([seed, episode]).generate_state(1, np.uint32)[0]
    return int(word) | TRAIN_SEED_BIT


def exploration_rng(seed: int, episode: int) -> np.random.Generator:
    """The exploration draws of training episode ``episode`` when episodes are played in
    worker processes (``num_envs`` > 1): from (seed, episode) alone, never from which worker
    plays it or when."""
    return np.random.default_rng(np.random.SeedSequence([seed, episode, EXPLORATION_KEY]))


def available_cores() -> int:
    """The cores this process may run on (its affinity where the platform tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on every platform
        return os.cpu_count() or 1


def parse_randomize(items: list[str] | None) -> dict[str, tuple[float, float]]:
    """['NAME=LOW:HIGH', ...] -> {name: (low, high)}; both ends valid scenario values."""
    ranges: dict[str, tuple[float, float]] = {}
    for text in items or []:
        name, sep, span = text.partition("=")
        lo_text, colon, hi_text = span.partition(":")
        if not sep or not colon:
            raise ValueError(f"'{text}' must look like NAME=LOW:HIGH")
        if name not in CONDITION_FIELDS:
            raise ValueError(f"unknown parameter '{name}' (known: {', '.join(CONDITION_FIELDS)})")
        if name == "actuator_delay":
            raise ValueError("actuator_delay takes whole control periods; sweep it instead")
        try:
            lo, hi = float(lo_text), float(hi_text)
        except ValueError:
            raise ValueError(f"'{text}': LOW and HIGH must be numbers") from None
        if not lo <= hi:
            raise ValueError(f"'{text}': LOW must be <= HIGH")
        for value in (lo, hi):
            ScenarioConfig.from_overrides(**{name: value})  # names the field and its range
        if name in ranges:
            raise ValueError(f"'{name}' is given twice")
        ranges[name] = (lo, hi)
    return ranges


def episode_conditions(ranges: dict[str, tuple[float, float]], seed: int,
                       episode: int) -> dict[str, float]:
    """The conditions of one training episode: drawn from (seed, episode) alone, so a resumed
    run draws the same ones."""
    if not ranges:
        return {}
    rng = np.random.default_rng([seed, episode, 0x5EED])
    return {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in sorted(ranges.items())}


def check_config(a: TrainConfig) -> None:
    """Refuse bad arguments before any work, naming every one of them (UserError)."""
    from hrl_mujoco.agent.dqn import parse_hidden

    problems: list[str] = []

    def need(ok: bool, name: str, rule: str) -> None:
        if not ok:
            value = getattr(a, name)
            problems.append(f"--{name.replace('_', '-')} must be {rule}, got {value!r}")

    def finite(name: str) -> bool:
        v = getattr(a, name)
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if a.out is None:
        raise UserError("--out DIR is required")
    need(a.method in TRAINED_METHODS, "method", f"one of {', '.join(TRAINED_METHODS)}")
    need(a.episodes > 0, "episodes", "> 0")
    need(a.seed >= 0, "seed", ">= 0")
    need(a.checkpoint_every > 0, "checkpoint_every", "> 0")
    need(a.warmup_episodes >= 0, "warmup_episodes", ">= 0")
    need(finite("gamma") and 0.0 <= a.gamma <= 1.0, "gamma", "in [0, 1]")
    need(finite("learning_rate") and a.learning_rate > 0.0, "learning_rate", "> 0")
    need(a.buffer_size > 0, "buffer_size", "> 0")
    need(a.batch_size > 0, "batch_size", "> 0")
    need(finite("epsilon_start") and 0.0 <= a.epsilon_start <= 1.0, "epsilon_start",
         "in [0, 1]")
    need(finite("epsilon_decay") and 0.0 < a.epsilon_decay <= 1.0, "epsilon_decay", "in (0, 1]")
    need(finite("epsilon_min") and 0.0 <= a.epsilon_min <= 1.0, "epsilon_min", "in [0, 1]")
    need(finite("updates_per_step") and a.updates_per_step >= 0.0, "updates_per_step", ">= 0")
    need(a.target_update_every > 0, "target_update_every", "> 0")
    need(finite("tau") and 0.0 < a.tau <= 1.0, "tau", "in (0, 1]")
    need(a.lstm_size >= 0, "lstm_size", ">= 0")
    need(finite("reward_scale") and a.reward_scale > 0.0, "reward_scale", "> 0")
    need(finite("max_grad_norm") and a.max_grad_norm >= 0.0, "max_grad_norm", ">= 0")
    need(a.threads >= 1, "threads", ">= 1")
    cores = available_cores()
    need(1 <= a.num_envs <= cores, "num_envs", f"in 1..{cores} (this machine's cores)")
    need(a.validate_every >= 0, "validate_every", ">= 0")
    if a.demo_margin is not None:
        need(finite("demo_margin") and a.demo_margin >= 0.0, "demo_margin", ">= 0")
    need(a.demo_batch > 0, "demo_batch", "> 0")
    if a.pretrain_updates is not None:
        need(a.pretrain_updates >= 0, "pretrain_updates", ">= 0")
    need(finite("exploration_seconds") and a.exploration_seconds > 0.0, "exploration_seconds",
         "> 0")
    try:
        parse_randomize(a.randomize)
    except ValueError as exc:
        problems.append(f"--randomize: {exc}")
    try:
        parse_hidden(a.hidden)
    except ValueError:
        problems.append(f"--hidden must be comma-separated positive widths, got {a.hidden!r}")
    if a.method == "hddqn-pid-lstm" and a.lstm_size == 0:
        problems.append("--lstm-size must be > 0 for hddqn-pid-lstm")
    if problems:
        raise UserError("invalid arguments: " + "; ".join(problems))


def method_default(a: TrainConfig, name: str) -> Any:
    """The argument ``name`` as given, or the method's own value where it was left out."""
    value = getattr(a, name)
    return getattr(METHODS[a.method], name) if value is None else value


def dqn_config(a: TrainConfig) -> Any:
    from hrl_mujoco.agent.dqn import DQNConfig, parse_hidden

    return DQNConfig(gamma=a.gamma, learning_rate=a.learning_rate,
                     lstm_size=a.lstm_size if METHODS[a.method].lstm else 0,
                     hidden=parse_hidden(a.hidden), reward_scale=a.reward_scale,
                     max_grad_norm=a.max_grad_norm, target_update_every=a.target_update_every,
                     tau=a.tau, demo_margin=float(method_default(a, "demo_margin")))


def recorded_args(a: TrainConfig) -> dict[str, Any]:
    """The settings as a run's files record them: ``out`` is the run folder itself, ".", so
    the files hold no path of the machine that made them."""
    return {**dataclasses.asdict(a), "out": "."}


def method_fields(spec: MethodSpec, scenario: ScenarioConfig,
                  user_fields: Collection[str] = ()) -> dict[str, Any]:
    """The scenario fields the method sets (``spec.env_overrides``) that the user did not set
    (``user_fields``: the names given with --set): the user's own value of a field wins, e.g.
    ``--set observe_pose=false`` trains hddqn without its pose. The method's ``control`` is what
    the method is, so another value of it is a UserError."""
    user = {flat_name(name) for name in user_fields}
    fixed, mine = spec.env_overrides.get("control"), scenario.get("control")
    if "control" in user and fixed is not None and mine != fixed:
        raise UserError(f"--set control={mine}: {spec.name} runs control={fixed}; pick a "
                        f"method that runs control={mine} instead")
    return {k: v for k, v in spec.env_overrides.items() if k not in user}
