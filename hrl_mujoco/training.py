"""``hrl-mujoco train``: the paper's Algorithm 1, hierarchical Double DQN over PID waypoints.

Read top to bottom: arguments (one dataclass, a line of help each), checks, seeding, then the
loop. The first ``warmup_episodes`` act with the slot rule and only fill the replay; after them
every episode acts epsilon-greedy at both levels and is followed by Double DQN updates on
bootstrapped random 3-step sequences from the replay (hrl_mujoco/agent).

Reproducibility: one seed fixes the networks' initial weights, the exploration and replay draws
(one numpy Generator) and every episode's scenario (env seed from (seed, episode index)). torch
runs with a fixed thread count and deterministic algorithms. A checkpoint holds everything that
changes while training (weights, optimiser states, replay, epsilon, counters, RNG states), so
``--resume`` continues exactly where an uninterrupted run would be.

Run folder (--out): config.json (arguments + scenario), progress.csv (one row per episode),
checkpoint.pt (every --checkpoint-every episodes, at the end, and on Ctrl-C), tb/ (TensorBoard
scalars charts/* and losses/*, when tensorboard is installed).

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

Heavy modules (torch, the env) are imported inside the functions: ``hrl_mujoco.cli`` imports
this module for ``TrainArgs``, and every command would otherwise pay for torch's import.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import math
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

import numpy as np

HISTORY = 3  # observation steps the networks see (paper, Fig. 2)
WINDOW = 100  # episodes in the running success / collision / return figures
TRAIN_SEED_BIT = 1 << 31  # set in every training-episode env seed (see episode_seed)
CSV_NAME, CONFIG_NAME, TB_NAME = "progress.csv", "config.json", "tb"


def arg(default: Any, help: str, **extra: Any) -> Any:
    """The same field helper as ``hrl_mujoco.cli.arg`` (not imported: cli imports this module)."""
    return dataclasses.field(default=default, metadata={"help": help, **extra})


@dataclasses.dataclass
class TrainArgs:
    """Train a (hierarchical) Double DQN agent (Algorithm 1) and checkpoint it."""

    method: Literal["hddqn-pid-lstm", "hddqn-pid", "ddqn-pid", "hddqn"] = arg(
        "hddqn-pid-lstm", "method to train")
    noise: bool = arg(False, "train with Gaussian observation noise (cli.NOISE_STD)")
    noise_std: float | None = arg(None, "noise level to use instead of --noise's")
    randomize: list[str] | None = arg(None, "NAME=LOW:HIGH (repeatable): a condition drawn "
                                            "uniformly per episode, e.g. tyre_friction=0.4:1.0")
    episodes: int = arg(2000, "training episodes, the warm-start episodes included (paper: 2000)")
    seed: int = arg(0, "seed of the weights, exploration, replay draws and episodes (>= 0)")
    out: str | None = arg(None, "run folder (required): config.json, progress.csv, checkpoint.pt")
    resume: bool = arg(False, "continue the run in --out from its checkpoint")
    gains: str | None = arg(None, "PID gains file (default: controllers/default_gains.json)")
    checkpoint_every: int = arg(100, "write the checkpoint every K episodes (and at the end)")
    quiet: bool = arg(False, "no progress bar")
    # --- hyperparameters ---------------------------------------------------------------------
    warmup_episodes: int = arg(100, "first episodes acted by the slot rule, replay only (paper)")
    gamma: float = arg(0.8, "discount factor (authors)")
    learning_rate: float = arg(2.5e-4, "RMSprop learning rate (authors)")
    buffer_size: int = arg(10_000, "replay capacity in transitions (authors)")
    batch_size: int = arg(64, "sequences per update (authors)")
    epsilon_start: float = arg(1.0, "exploration rate of the first learning episode (authors)")
    epsilon_decay: float = arg(0.999, "epsilon factor per decay (authors: 0.999)")
    epsilon_schedule: Literal["episode", "step"] = arg(
        "episode", "decay epsilon after every learning episode (ours, measured), or every step")
    epsilon_min: float = arg(0.01, "epsilon floor")
    updates_per_step: float = arg(1.0, "gradient updates per env step collected, run after "
                                       "each episode (fractions carry over)")
    target_update_every: int = arg(100, "updates between target-network syncs")
    tau: float = arg(1.0, "sync: target <- tau * online + (1 - tau) * target (1: hard copy)")
    lstm_size: int = arg(64, "LSTM units, hddqn-pid-lstm only (authors: 512; 64 measured)")
    hidden: str = arg("64,64", "widths of the fully-connected ReLU layers (authors: 256,64)")
    reward_scale: float = arg(100.0, "rewards are divided by this for learning (Q in its units)")
    max_grad_norm: float = arg(10.0, "clip each update's gradient norm to this (0: no clip)")
    threads: int = arg(1, "torch CPU threads (fixed, for reproducible numbers)")


# Arguments that may change between a run and its --resume without changing its result.
RESUME_FREE = ("episodes", "out", "resume", "checkpoint_every", "quiet")


def episode_seed(seed: int, episode: int) -> int:
    """Env seed of training episode ``episode``: from (seed, episode), in [2^31, 2^32).

    Evaluation uses seeds ``seed + k`` (eval/evaluation.py); any below 2^31 can never be a
    training scenario.
    """
    word = np.random.SeedSequence([seed, episode]).generate_state(1, np.uint32)[0]
    return int(word) | TRAIN_SEED_BIT


def _noise_std(a: TrainArgs) -> float:
    from hrl_mujoco.cli import NOISE_STD

    return a.noise_std if a.noise_std is not None else NOISE_STD if a.noise else 0.0


def parse_randomize(items: list[str] | None) -> dict[str, tuple[float, float]]:
    """['NAME=LOW:HIGH', ...] -> {name: (low, high)}; both ends valid scenario values."""
    from hrl_mujoco.config import CONDITION_FIELDS, ScenarioConfig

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


def check_args(a: TrainArgs) -> None:
    """Refuse bad arguments before any work, naming every one of them (UserError)."""
    from hrl_mujoco.agent.checkpoint import user_error
    from hrl_mujoco.agent.dqn import parse_hidden
    from hrl_mujoco.agent.methods import METHODS

    problems: list[str] = []

    def need(ok: bool, name: str, rule: str) -> None:
        if not ok:
            value = getattr(a, name)
            problems.append(f"--{name.replace('_', '-')} must be {rule}, got {value!r}")

    def finite(name: str) -> bool:
        v = getattr(a, name)
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if a.out is None:
        raise user_error("--out DIR is required")
    need(a.method in METHODS, "method", f"one of {', '.join(METHODS)}")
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
    if a.noise_std is not None:
        need(finite("noise_std") and a.noise_std >= 0.0, "noise_std", ">= 0")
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
        raise user_error("invalid arguments: " + "; ".join(problems))


def dqn_config(a: TrainArgs) -> Any:
    from hrl_mujoco.agent.dqn import DQNConfig, parse_hidden
    from hrl_mujoco.agent.methods import METHODS

    return DQNConfig(gamma=a.gamma, learning_rate=a.learning_rate,
                     lstm_size=a.lstm_size if METHODS[a.method].lstm else 0,
                     hidden=parse_hidden(a.hidden), reward_scale=a.reward_scale,
                     max_grad_norm=a.max_grad_norm, target_update_every=a.target_update_every,
                     tau=a.tau)


class History:
    """The last ``length`` observations, oldest first; an episode starts with its first repeated."""

    def __init__(self, length: int = HISTORY):
        self.length = length
        self.steps: np.ndarray | None = None

    def reset(self, obs: np.ndarray) -> None:
        self.steps = np.repeat(np.asarray(obs, dtype=np.float32)[None], self.length, axis=0)

    def push(self, obs: np.ndarray) -> None:
        assert self.steps is not None
        self.steps = np.concatenate([self.steps[1:], np.asarray(obs, dtype=np.float32)[None]])


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """Hold Ctrl-C while the replay, networks and counters change, then raise it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None
                      else signal.default_int_handler)
    if received:
        raise KeyboardInterrupt


class RunLog:
    """progress.csv (one row per episode) and TensorBoard scalars, resumable at an episode."""

    def __init__(self, out: Path, columns: list[str], start_episode: int):
        self.columns = columns
        path = out / CSV_NAME
        kept: list[str] = []
        if start_episode > 0 and path.exists():  # drop rows newer than the checkpoint
            with open(path, newline="") as f:
                lines = f.read().splitlines()
            if lines and lines[0].split(",") == columns:
                kept = [ln for ln in lines[1:] if ln.split(",", 1)[0].isdigit()
                        and int(ln.split(",", 1)[0]) < start_episode][:start_episode]
        # Rewritten atomically (a kill now keeps the old log), then appended row by row.
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(",".join(columns) + "\n" + "".join(ln + "\n" for ln in kept))
        os.replace(tmp, path)
        self.file = open(path, "a", newline="")  # noqa: SIM115 - open for the run, see close()
        self.writer = csv.writer(self.file, lineterminator="\n")
        self.tb = None
        try:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(out / TB_NAME), purge_step=start_episode or None)
        except ImportError:  # tensorboard is optional
            pass

    def row(self, values: dict[str, Any]) -> None:
        self.writer.writerow([_fmt(values[c]) for c in self.columns])
        self.file.flush()

    def scalars(self, step: int, values: dict[str, float]) -> None:
        if self.tb is not None:
            for name, value in values.items():
                self.tb.add_scalar(name, value, step)

    def close(self) -> None:
        self.file.close()
        if self.tb is not None:
            self.tb.close()


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return repr(value)  # round-trips exactly: two runs compare number by number
    return "" if value is None else str(value)


def run_config(a: TrainArgs, scenario: dict[str, Any], env_overrides: dict[str, Any]
               ) -> dict[str, Any]:
    from hrl_mujoco.agent.methods import METHODS

    spec = METHODS[a.method]
    return {"args": dataclasses.asdict(a), "method": dataclasses.asdict(spec),
            "env_overrides": env_overrides, "scenario": scenario, "history": HISTORY}


def _prepare_out(a: TrainArgs, scenario: dict[str, Any]) -> dict[str, Any] | None:
    """Check the run folder before anything is written; return the checkpoint when resuming."""
    from hrl_mujoco.agent.checkpoint import FILENAME, load_checkpoint, user_error
    from hrl_mujoco.env import OBS_SIZE

    out = Path(a.out)  # type: ignore[arg-type]
    if out.exists() and not out.is_dir():
        raise user_error(f"--out {out} is a file, not a folder")
    if not a.resume:
        if (out / FILENAME).exists():
            raise user_error(f"{out} already holds a run ({FILENAME}); use --resume to continue "
                             f"it or another --out")
        return None
    ckpt = load_checkpoint(out if out.is_dir() else out / FILENAME, method=a.method,
                           obs_size=OBS_SIZE)
    mine, theirs = dataclasses.asdict(a), ckpt["args"]
    differ = [k for k in mine if k not in RESUME_FREE and theirs.get(k, mine[k]) != mine[k]]
    if differ:
        shown = ", ".join(f"--{k.replace('_', '-')} {theirs[k]!r} (got {mine[k]!r})"
                          for k in differ)
        raise user_error(f"{out} was trained with different settings: {shown}")
    changed = [k for k in scenario if ckpt["scenario"].get(k) != scenario[k]]
    if changed:
        raise user_error(f"{out} was trained in another scenario (fields {', '.join(changed)}); "
                         f"it cannot be resumed exactly")
    return ckpt


def train(a: TrainArgs) -> dict[str, Any]:
    """Algorithm 1. Returns a summary; raises KeyboardInterrupt after saving on Ctrl-C."""
    import torch
    from tqdm import tqdm

    from hrl_mujoco.agent.checkpoint import FILENAME, FORMAT, VERSION, save_checkpoint, user_error
    from hrl_mujoco.agent.dqn import make_agent
    from hrl_mujoco.agent.methods import METHODS
    from hrl_mujoco.agent.replay import EpisodicReplayBuffer
    from hrl_mujoco.cli import write_json_atomic
    from hrl_mujoco.env import OBS_SIZE, LaneChangeEnv, obs_scale
    from hrl_mujoco.policies import SlotPolicy

    # --- checks: everything the user gave, before anything is written -------------------------
    check_args(a)
    spec = METHODS[a.method]
    env_overrides: dict[str, Any] = {**spec.env_overrides, "noise_std": _noise_std(a)}
    if a.gains is not None:
        env_overrides["gains"] = a.gains
    env = LaneChangeEnv(**env_overrides)  # validates the scenario and the gains file
    randomized = parse_randomize(a.randomize)
    scenario = env.config.to_dict()
    ckpt = _prepare_out(a, scenario)
    out = Path(a.out)  # type: ignore[arg-type]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise user_error(f"cannot create --out {out}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise user_error(f"--out {out} is not writable")

    # --- seeding, once, here --------------------------------------------------------------------
    torch.manual_seed(a.seed)
    torch.set_num_threads(a.threads)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(np.random.SeedSequence([a.seed]))  # exploration + replay draws

    scale = obs_scale(env.config)
    cfg = dqn_config(a)
    agent = make_agent(spec.hierarchical, scale, HISTORY, cfg)
    buffer = EpisodicReplayBuffer(a.buffer_size, OBS_SIZE, HISTORY)
    warm_policy = SlotPolicy(env.config)
    epsilon, env_steps, credit, start = a.epsilon_start, 0, 0.0, 0
    recent: deque[tuple[bool, bool, float]] = deque(maxlen=WINDOW)  # success, collision, return
    if ckpt is not None:
        try:
            agent.load_state_dict(ckpt["agent"])
            buffer.load_state_dict(ckpt["replay"])
            p = ckpt["progress"]
            epsilon, env_steps, credit, start = (p["epsilon"], p["env_steps"],
                                                 p["update_credit"], ckpt["episode"])
            recent.extend(zip(p["recent_success"], p["recent_collision"], p["recent_return"]))
            torch.set_rng_state(ckpt["rng"]["torch"])
            rng.bit_generator.state = ckpt["rng"]["numpy"]
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise user_error(f"{out / FILENAME} cannot be resumed: "
                             f"{str(exc).strip().splitlines()[0][:160]}") from None

    config = run_config(a, scenario, env_overrides)
    write_json_atomic(out / CONFIG_NAME, config)
    loss_keys = ["option_td_loss", "planner_td_loss", "option_q_values", "planner_q_values"] \
        if spec.hierarchical else ["td_loss", "q_values"]
    columns = ["episode", "env_seed", "warm_start", "return", "option_return", "planner_return",
               "success", "collision", "lane_invasion", "termination", "steps", "sim_seconds",
               "epsilon", "updates", *loss_keys, "success_rate", "collision_rate",
               "mean_return"]
    log = RunLog(out, columns, start)

    def save(episodes_done: int) -> None:
        save_checkpoint(out / FILENAME, {
            "format": FORMAT, "version": VERSION, "method": a.method, "obs_size": OBS_SIZE,
            "history": HISTORY, "obs_scale": [float(s) for s in scale],
            "network": {"hierarchical": spec.hierarchical, "lstm_size": cfg.lstm_size,
                        "hidden": list(cfg.hidden)},
            "env_overrides": env_overrides, "noise_std": env_overrides["noise_std"],
            "scenario": scenario, "args": dataclasses.asdict(a), "episode": episodes_done,
            "agent": agent.state_dict(), "replay": buffer.state_dict(),
            "progress": {"epsilon": epsilon, "env_steps": env_steps, "update_credit": credit,
                         "recent_success": [r[0] for r in recent],
                         "recent_collision": [r[1] for r in recent],
                         "recent_return": [r[2] for r in recent]},
            "rng": {"torch": torch.get_rng_state(), "numpy": rng.bit_generator.state},
        })

    history = History(HISTORY)
    bar = tqdm(range(start, a.episodes), initial=start, total=a.episodes, desc=a.method,
               unit="ep", disable=a.quiet, dynamic_ncols=True)
    wall0, episode, completed = time.perf_counter(), start, start
    update_seconds = 0.0  # wall time in gradient updates (the rest: env, logging, checkpoints)
    rng_at_start = rng.bit_generator.state
    try:
        for episode in bar:
            warm = episode < a.warmup_episodes
            rng_at_start = rng.bit_generator.state  # a Ctrl-C mid-episode rolls back to here
            if episode == a.warmup_episodes:
                recent.clear()  # the running figures measure the learner, not the slot rule

            # --- one episode (Algorithm 1, lines 6-18) -----------------------------------------
            seed = episode_seed(a.seed, episode)
            if randomized:
                env.set_conditions(**episode_conditions(randomized, a.seed, episode))
            obs, _ = env.reset(seed=seed)
            history.reset(obs)
            eps = epsilon
            steps: list[tuple[np.ndarray, np.ndarray, int, int, float, float, float]] = []
            ret = ret_o = ret_p = 0.0
            collided = invaded = False
            while True:
                if warm and spec.slot_warm_start:
                    option, choice = warm_policy(obs)
                else:
                    option, choice = agent.act(history.steps, 1.0 if warm else eps, rng)
                next_obs, reward, terminated, truncated, info = env.step((option, choice))
                steps.append((obs, next_obs, option, choice, info["reward_option"],
                              info["reward_planner"], float(terminated)))
                ret, ret_o, ret_p = (ret + reward, ret_o + info["reward_option"],
                                     ret_p + info["reward_planner"])
                collided |= info["collision"]
                invaded |= info["lane_invasion"]
                if not warm and a.epsilon_schedule == "step":
                    eps = max(a.epsilon_min, eps * a.epsilon_decay)
                history.push(next_obs)
                obs = next_obs
                if terminated or truncated:
                    break

            # --- store, then train (line 19); Ctrl-C waits until this is consistent ------------
            with sigint_deferred():
                buffer.add_episode(*(np.array(column) for column in zip(*steps)))
                env_steps += len(steps)
                losses: list[dict[str, float]] = []
                if not warm:
                    credit += len(steps) * a.updates_per_step
                    n_updates = int(credit)
                    credit -= n_updates
                    t_update = time.perf_counter()
                    for _ in range(n_updates):
                        losses.append(agent.update(buffer.sample(a.batch_size, rng)))
                    update_seconds += time.perf_counter() - t_update
                    if a.epsilon_schedule == "episode":
                        eps = max(a.epsilon_min, eps * a.epsilon_decay)
                epsilon = eps
                recent.append((bool(info["success"]), collided, ret))
                n = len(recent)
                running = {"success_rate": 100.0 * sum(r[0] for r in recent) / n,
                           "collision_rate": 100.0 * sum(r[1] for r in recent) / n,
                           "mean_return": sum(r[2] for r in recent) / n}
                mean_losses = {k: float(np.mean([d[k] for d in losses])) if losses else None
                               for k in loss_keys}
                log.row({"episode": episode, "env_seed": seed, "warm_start": warm,
                         "return": ret, "option_return": ret_o, "planner_return": ret_p,
                         "success": bool(info["success"]), "collision": collided,
                         "lane_invasion": invaded, "termination": info["termination"],
                         "steps": len(steps), "sim_seconds": info["sim_time"],
                         "epsilon": epsilon, "updates": agent.updates, **mean_losses,
                         **running})
                wall = time.perf_counter() - wall0
                log.scalars(episode, {
                    "charts/episodic_return": ret, "charts/success_rate": running["success_rate"],
                    "charts/collision_rate": running["collision_rate"],
                    "charts/mean_return": running["mean_return"], "charts/epsilon": epsilon,
                    "charts/episode_steps": len(steps),
                    "charts/episodes_per_second": (episode + 1 - start) / max(wall, 1e-9),
                    **{f"losses/{k}": v for k, v in mean_losses.items() if v is not None}})
                bar.set_postfix(success=f"{running['success_rate']:.0f}%",
                                collision=f"{running['collision_rate']:.0f}%",
                                ret=f"{running['mean_return']:.0f}", eps=f"{epsilon:.2f}")
                if (episode + 1) % a.checkpoint_every == 0 or episode + 1 == a.episodes:
                    save(episode + 1)
                completed = episode + 1
    except KeyboardInterrupt:
        # Mid-episode, the replay, networks and counters are as the last episode left them:
        # undo the draws the unfinished episode made, and save. The store-and-train block holds
        # Ctrl-C until it ends, so it never stops half-way.
        if completed == episode:
            rng.bit_generator.state = rng_at_start
        save(completed)
        bar.close()
        print(f"interrupted: checkpoint at episode {completed} in {out / FILENAME}; continue "
              f"with --resume", file=sys.stderr)
        raise
    finally:
        bar.close()
        log.close()
        env.close()
    return {"out": str(out), "method": a.method, "episodes": a.episodes,
            "resumed_from": start, "updates": agent.updates, "epsilon": epsilon,
            "wall_seconds": time.perf_counter() - wall0, "update_seconds": update_seconds,
            "running_success_rate": 100.0 * sum(r[0] for r in recent) / max(len(recent), 1),
            "checkpoint": str(out / FILENAME)}


def cmd_train(a: TrainArgs) -> int:
    """The ``train`` verb: 0 when done, 130 after Ctrl-C (checkpoint saved)."""
    try:
        summary = train(a)
    except KeyboardInterrupt:
        return 130
    print(json.dumps(summary, indent=2))
    return 0


# --- evaluation of a trained run ---------------------------------------------------------------
class CheckpointPolicy:
    """The greedy policy of a checkpoint: keeps its own 3-step history; reset() clears it.

    ``env_overrides`` are the scenario fields the run trained with (noise_std, control, gains):
    evaluate it in the same scenario unless asked otherwise.
    """

    def __init__(self, agent: Any, meta: dict[str, Any]):
        self.agent = agent
        self.meta = meta
        self.method: str = meta["method"]
        self.noise_std: float = meta["noise_std"]
        self.env_overrides: dict[str, Any] = dict(meta["env_overrides"])
        self.history = History(meta["history"])
        self._rng = np.random.default_rng(0)  # unused at epsilon 0; act() wants one

    def reset(self) -> None:
        self.history.steps = None

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        if self.history.steps is None:
            self.history.reset(obs)
        else:
            self.history.push(obs)
        return self.agent.act(self.history.steps, 0.0, self._rng)


def load_checkpoint_policy(path: str | os.PathLike, method: str | None = None
                           ) -> CheckpointPolicy:
    """A run folder (or its checkpoint.pt) -> its greedy policy. Bad input: one UserError."""
    from hrl_mujoco.agent.checkpoint import checkpoint_file, load_checkpoint, user_error
    from hrl_mujoco.agent.dqn import DQNConfig, make_agent
    from hrl_mujoco.env import OBS_SIZE

    ckpt = load_checkpoint(path, method=method, obs_size=OBS_SIZE)
    file = checkpoint_file(path)
    try:
        net = ckpt["network"]
        cfg = DQNConfig(lstm_size=int(net["lstm_size"]),
                        hidden=tuple(int(h) for h in net["hidden"]))
        agent = make_agent(bool(net["hierarchical"]), np.asarray(ckpt["obs_scale"]),
                           int(ckpt["history"]), cfg)
        agent.load_policy_state({name: level["online"]
                                 for name, level in ckpt["agent"]["levels"].items()})
        meta = {k: ckpt[k] for k in ("method", "noise_std", "env_overrides", "history",
                                     "episode", "args")}
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise user_error(f"{file} does not match its method {ckpt['method']}: "
                         f"{reason[:160]}") from None
    for level in agent.levels.values():
        level.online.eval()
    return CheckpointPolicy(agent, meta)


def read_progress(path: str | os.PathLike) -> list[dict[str, str]]:
    """progress.csv of a run folder as a list of rows (strings), for benchmarks and tables."""
    with open(Path(path) / CSV_NAME, newline="") as f:
        return list(csv.DictReader(f))
