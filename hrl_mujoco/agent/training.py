"""``hrl-mujoco train``: the paper's Algorithm 1, hierarchical Double DQN over PID waypoints.

The settings (``TrainConfig``), their checks and what follows from them alone are in
hrl_mujoco/agent/training_config.py, importable from here too. This module is the ``Trainer``:
set-up and seeding in the constructor, then one episode at a time. The first
``warmup_episodes`` act with the slot rule and only fill the replay; after them every episode
acts epsilon-greedy at both levels and is followed by Double DQN updates on bootstrapped random
3-step sequences from the replay (hrl_mujoco/agent).

Reproducibility: one seed fixes the networks' initial weights, the exploration and replay draws
(one numpy Generator) and every episode's scenario (env seed from (seed, episode index)). torch
runs with a fixed thread count and deterministic algorithms. A checkpoint holds everything that
changes while training (weights, optimiser states, replay, epsilon, counters, RNG states), so
``--resume`` continues exactly where an uninterrupted run would be. Ctrl-C or SIGTERM stops the
run between whole steps of its state: within a rollout at once (its episode is played again on
resume), within the store-and-train block at its end (the episode counts as done), within the
DQfD pre-training after the update under way (the resumed run does the rest); then it saves.

Run folder (--out): config.json (arguments + scenario), progress.csv (one row per episode),
checkpoint.pt (every --checkpoint-every episodes, at the end, and on Ctrl-C or SIGTERM), tb/
(TensorBoard scalars charts/* and losses/*, when tensorboard is installed).

torch and the env are imported inside the functions: the command line imports ``TrainConfig``
from here without paying for torch's import.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from collections import deque
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.agent.methods import METHODS
from hrl_mujoco.agent.run_log import CSV_NAME, RunLog
from hrl_mujoco.agent.training_config import (
    RESUME_FREE,
    TRAIN_SEED_BIT,  # noqa: F401  (importable from here)
    TrainConfig,
    check_config,
    dqn_config,
    episode_conditions,
    episode_seed,
    method_default,
    method_fields,
    parse_randomize,
    recorded_args,
)
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.interrupts import held, stop_signals
from hrl_mujoco.base.provenance import library_versions, provenance, versions_moved
from hrl_mujoco.envs.config import ScenarioConfig, fields_before, flat_record

WINDOW = 100  # episodes in the running success / collision / return figures
CONFIG_NAME = "config.json"
SUMMARY_NAME = "summary.json"  # what run() returned, written when the training is complete


def _recorded_versions(config_path: Path) -> dict[str, str]:
    """The library versions a run's config.json recorded ({} for runs from before they were,
    or an unreadable file: the resume itself needs only the checkpoint)."""
    try:
        versions = json.loads(config_path.read_text()).get("versions", {})
    except (OSError, ValueError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in versions.items()} if isinstance(versions, dict) else {}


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


class Trainer:
    """Algorithm 1, one episode at a time. Construction checks everything the user gave and
    writes nothing until it all holds; ``run()`` trains and returns a summary."""

    def __init__(self, a: TrainConfig, scenario: ScenarioConfig | None = None,
                 noise_std: float = 0.0, user_fields: Collection[str] = ()):
        from hrl_mujoco.base.triton_guard import load_triton_isolated

        # Before any torch call: torch.use_deterministic_algorithms already loads triton,
        # which must not bind to a GL driver's LLVM that the caller may have loaded.
        load_triton_isolated()
        import torch

        from hrl_mujoco.agent.dqn import make_agent
        from hrl_mujoco.agent.replay import EpisodicReplayBuffer

        check_config(a)
        self.args, self.spec = a, METHODS[a.method]
        given = scenario or ScenarioConfig()
        config = given.replace(**method_fields(self.spec, given, user_fields),
                               noise_std=noise_std)
        # What a greedy policy of this run needs to rebuild its env (the checkpoint keeps it).
        self.env_overrides: dict[str, Any] = {**config.overrides(), "noise_std": noise_std}
        self.env = self._make_env(config)  # loads the gains file
        self.randomized = parse_randomize(a.randomize)
        self.scenario = config.to_dict()
        self.history_length = self.env.config.observation.obs_history
        ckpt = self._prepare_out()

        # --- seeding, once, here ---------------------------------------------------------------
        torch.manual_seed(a.seed)
        torch.set_num_threads(a.threads)
        torch.use_deterministic_algorithms(True)
        self.rng = np.random.default_rng(np.random.SeedSequence([a.seed]))  # exploration, replay

        self.obs_scale = self._obs_scale()
        self.dqn = dqn_config(a)
        self.n_options = int(self.env.action_space.nvec[0])  # the env's options: 2 here
        self.agent = make_agent(self.spec.hierarchical, self.obs_scale, self.history_length,
                                self.dqn, n_options=self.n_options)
        self.buffer = EpisodicReplayBuffer(a.buffer_size, self.env.obs_size, self.history_length)
        # The warm-start episodes again, never overwritten by the learner's (demo_margin > 0).
        self.demos = (EpisodicReplayBuffer(a.buffer_size, self.env.obs_size, self.history_length)
                      if self.dqn.demo_margin > 0.0 else None)
        self.pretrain_updates = int(method_default(a, "pretrain_updates"))
        self.pretrained = 0  # pre-training updates done
        self.warm_policy = self._warm_policy(self.env)
        self.epsilon, self.env_steps, self.update_credit, self.start = a.epsilon_start, 0, 0.0, 0
        self.recent: deque[tuple[bool, bool, float]] = deque(maxlen=WINDOW)  # success, coll., ret.
        if ckpt is not None:
            self._restore(ckpt)
        self.update_seconds = 0.0  # wall time in gradient updates

    def new_history(self) -> Any:
        from hrl_mujoco.agent.history import History

        return History(self.history_length)

    # --- the env the run trains in (hrl_mujoco/agent/scenario_training.py: scenario files) ---
    def _make_env(self, config: ScenarioConfig) -> Any:
        from hrl_mujoco.envs.lane_change import LaneChangeEnv

        return LaneChangeEnv(config=config)

    def _obs_scale(self) -> np.ndarray:
        from hrl_mujoco.envs.lane_change import obs_scale

        return obs_scale(self.env.config)

    def _warm_policy(self, env: Any) -> Any:
        """The warm-start episodes' policy in ``env`` (the run's env, or a copy of it)."""
        from hrl_mujoco.agent.policies import rule_policy

        return rule_policy(self.spec.rule, env.config)

    def _recorded_extra(self) -> dict[str, Any]:
        """Entries config.json and the checkpoint hold beside the common ones."""
        return {}

    # --- set-up -------------------------------------------------------------------------------
    def _prepare_out(self) -> dict[str, Any] | None:
        """Check the run folder before anything is written; the checkpoint when resuming."""
        from hrl_mujoco.agent.checkpoint import FILENAME, load_checkpoint

        a = self.args
        out = self.out = Path(a.out)  # type: ignore[arg-type]
        if out.exists() and not out.is_dir():
            raise UserError(f"--out {out} is a file, not a folder")
        ckpt = None
        if not a.resume:
            if (out / FILENAME).exists():
                raise UserError(f"{out} already holds a run ({FILENAME}); use --resume to "
                                f"continue it or another --out")
        else:
            ckpt = load_checkpoint(out if out.is_dir() else out / FILENAME, method=a.method,
                                   obs_size=self.env.obs_size)
            mine, theirs = dataclasses.asdict(a), ckpt["args"]
            differ = [k for k in mine if k not in RESUME_FREE and theirs.get(k, mine[k]) != mine[k]]
            if differ:
                shown = ", ".join(f"--{k.replace('_', '-')} {theirs[k]!r} (got {mine[k]!r})"
                                  for k in differ)
                raise UserError(f"{out} was trained with different settings: {shown}")
            # A field the checkpoint lacks was added since, and ran at its default then.
            defaults, mine = ScenarioConfig().to_flat(), self.env.config.to_flat()
            # sections, or flat names in older runs; a default changed since: its value then
            theirs = {**fields_before(ckpt["scenario"]), **flat_record(ckpt["scenario"])}
            changed = [k for k in mine if theirs.get(k, defaults[k]) != mine[k]]
            if changed:
                raise UserError(f"{out} was trained in another scenario (fields "
                                f"{', '.join(changed)}); it cannot be resumed exactly")
            RunLog._rows_before(out / CSV_NAME, self._columns(), int(ckpt["episode"]))
            moved = versions_moved(_recorded_versions(out / CONFIG_NAME))
            if moved:
                print(f"warning: {out} was trained with {', '.join(moved)}; the resumed run "
                      f"need not match an uninterrupted one to the bit (constraints.txt has "
                      f"the versions of the committed results)", file=sys.stderr)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"cannot create --out {out}: {exc.strerror}") from None
        if not os.access(out, os.W_OK):
            raise UserError(f"--out {out} is not writable")
        return ckpt

    def _restore(self, ckpt: dict[str, Any]) -> None:
        import torch

        from hrl_mujoco.agent.checkpoint import FILENAME

        try:
            self.agent.load_state_dict(ckpt["agent"])
            self.buffer.load_state_dict(ckpt["replay"])
            if self.demos is not None:
                self.demos.load_state_dict(ckpt["demo_replay"])
            p = ckpt["progress"]
            self.epsilon, self.env_steps, self.update_credit, self.start = (
                p["epsilon"], p["env_steps"], p["update_credit"], ckpt["episode"])
            self.recent.extend(zip(p["recent_success"], p["recent_collision"],
                                   p["recent_return"]))
            # Checkpoints without the count: past the warm start it pre-trained, else not yet.
            self.pretrained = int(p.get("pretrain_updates_done", self.pretrain_updates
                                        if self.start > self.args.warmup_episodes else 0))
            torch.set_rng_state(ckpt["rng"]["torch"])
            self.rng.bit_generator.state = ckpt["rng"]["numpy"]
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise UserError(f"{self.out / FILENAME} cannot be resumed: "
                            f"{str(exc).strip().splitlines()[0][:160]}") from None

    def save(self, episodes_done: int) -> None:
        import torch

        from hrl_mujoco.agent.checkpoint import FILENAME, save_checkpoint, training_checkpoint

        a, recent = self.args, self.recent
        payload = training_checkpoint(
            method=a.method, obs_size=len(self.obs_scale), obs_scale=self.obs_scale, history=self.history_length,
            hierarchical=self.spec.hierarchical, lstm_size=self.dqn.lstm_size,
            hidden=self.dqn.hidden, n_options=self.n_options, env_overrides=self.env_overrides,
            scenario=self.scenario,
            args=recorded_args(a), episode=episodes_done, agent=self.agent.state_dict(),
            replay=self.buffer.state_dict(),
            demo_replay=None if self.demos is None else self.demos.state_dict(),
            progress={"epsilon": self.epsilon, "env_steps": self.env_steps,
                      "update_credit": self.update_credit, "pretrain_updates_done": self.pretrained,
                      "recent_success": [r[0] for r in recent],
                      "recent_collision": [r[1] for r in recent],
                      "recent_return": [r[2] for r in recent]},
            rng={"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state})
        save_checkpoint(self.out / FILENAME, {**payload, **self._recorded_extra()})

    # --- the loop -----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Algorithm 1. On Ctrl-C or SIGTERM, saves and raises ``Interrupted``."""
        from tqdm import tqdm

        from hrl_mujoco.agent.checkpoint import FILENAME
        from hrl_mujoco.base.files import write_json

        a = self.args
        write_json(self.out / CONFIG_NAME, {
            "args": recorded_args(a), "method": dataclasses.asdict(self.spec),
            "env_overrides": self.env_overrides, "scenario": self.scenario,
            "history": self.history_length, "versions": library_versions(),
            "gains_file": self.env.gains_file, "provenance": provenance(resumed=self.start > 0),
            **self._recorded_extra()})
        self.log = RunLog(self.out, self._columns(), self.start,
                          track=dataclasses.asdict(a) if a.track else None)
        bar = tqdm(range(self.start, a.episodes), initial=self.start, total=a.episodes,
                   desc=a.method, unit="ep", disable=a.quiet, dynamic_ncols=True)
        self.wall0 = time.perf_counter()
        # Episodes done, and the RNG state at the start of a rollout under way (else None).
        self.done, self.rollout_rng = self.start, None
        with stop_signals():
            try:
                for episode in bar:
                    self._train_episode(episode, bar)
            except KeyboardInterrupt as stop:
                # Mid-rollout, the replay, networks and counters are as the last episode left
                # them: undo the draws the unfinished episode made. A second signal now is
                # kept and dropped: the save completes.
                if self.rollout_rng is not None:
                    self.rng.bit_generator.state = self.rollout_rng
                with held(raise_at_end=False):
                    self.save(self.done)
                bar.close()
                how = f" by {stop}" if str(stop) else ""
                print(f"interrupted{how}: checkpoint at episode {self.done} in "
                      f"{self.out / FILENAME}; continue with --resume", file=sys.stderr)
                raise
            finally:
                bar.close()
                self.log.close()
                self.env.close()
        from hrl_mujoco.base.files import relative_paths, write_json

        summary = {"out": str(self.out), "method": a.method, "episodes": a.episodes,
                   "resumed_from": self.start, "updates": self.agent.updates,
                   "epsilon": self.epsilon, "wall_seconds": time.perf_counter() - self.wall0,
                   "update_seconds": self.update_seconds,
                   "running_success_rate": 100.0 * sum(r[0] for r in self.recent)
                   / max(len(self.recent), 1),
                   "checkpoint": str(self.out / FILENAME),
                   "provenance": provenance(resumed=self.start > 0)}
        # Kept beside the checkpoint: a study stopped after the training and before its
        # evaluation reads it back instead of losing the training's record.
        write_json(self.out / SUMMARY_NAME, relative_paths(summary, self.out))
        return summary

    def _columns(self) -> list[str]:
        return ["episode", "env_seed", "warm_start", "return", "option_return",
                "planner_return", "success", "collision", "lane_invasion", "termination",
                "steps", "sim_seconds", "epsilon", "updates", *self._loss_keys(),
                "success_rate", "collision_rate", "mean_return"]

    def _loss_keys(self) -> list[str]:
        keys = (["option_td_loss", "planner_td_loss", "option_q_values", "planner_q_values"]
                if self.spec.hierarchical else ["td_loss", "q_values"])
        if float(method_default(self.args, "demo_margin")) > 0.0:  # before self.demos exists
            keys += (["option_margin_loss", "planner_margin_loss"] if self.spec.hierarchical
                     else ["margin_loss"])
        return keys

    def _train_episode(self, episode: int, bar: Any) -> None:
        """One episode (Algorithm 1, lines 6-18), then store and train (line 19)."""
        a = self.args
        warm = episode < a.warmup_episodes
        if episode == a.warmup_episodes:
            self.recent.clear()  # the running figures measure the learner, not the slot rule
            self._pretrain()
        seed = episode_seed(a.seed, episode)
        if self.randomized:
            self.env.set_conditions(**episode_conditions(self.randomized, a.seed, episode))
        policy = ExplorationPolicy(a, self.env.config, self.agent, self.warm_policy, self.rng,
                                   self.epsilon, self.new_history(), warm)
        self.rollout_rng = self.rng.bit_generator.state  # a stop before the block undoes to here
        columns, result = collect_episode(self.env, policy, seed)
        with held():  # a stop signal waits until replay, networks, counters and log agree
            self._store(columns, warm)
            losses = [] if warm else self._learn(len(columns[0]))
            eps = policy.epsilon
            if not warm and a.epsilon_schedule == "episode":
                eps = max(a.epsilon_min, eps * a.epsilon_decay)
            self.epsilon = eps
            self.recent.append((result.success, result.collision, result.total_reward))
            self._log(episode, seed, warm, result, losses, bar)
            self.done, self.rollout_rng = episode + 1, None
            if (episode + 1) % a.checkpoint_every == 0 or episode + 1 == a.episodes:
                self.save(episode + 1)

    def _store(self, columns: list[np.ndarray], warm: bool) -> None:
        """An episode's transitions into the replay (and the warm-start replay)."""
        self.buffer.add_episode(*columns)
        if warm and self.demos is not None:
            self.demos.add_episode(*columns)
        self.env_steps += len(columns[0])

    def _learn(self, n_steps: int) -> list[dict[str, float]]:
        """``updates_per_step`` updates per collected step (fractions carry over)."""
        a = self.args
        self.update_credit += n_steps * a.updates_per_step
        n_updates = int(self.update_credit)
        self.update_credit -= n_updates
        t_update = time.perf_counter()
        losses = [self._update() for _ in range(n_updates)]
        self.update_seconds += time.perf_counter() - t_update
        return losses

    def _update(self) -> dict[str, float]:
        """One update: a replay batch, with warm-start transitions at its end if kept."""
        from hrl_mujoco.agent.replay import concat_samples

        a, batch = self.args, self.buffer.sample(self.args.batch_size, self.rng)
        if self.demos is None or not len(self.demos):
            return self.agent.update(batch)
        demos = self.demos.sample(a.demo_batch, self.rng)
        return self.agent.update(concat_samples(batch, demos), n_demo=a.demo_batch)

    def _pretrain(self) -> None:
        """DQfD's pre-training: ``pretrain_updates`` updates on the warm-start episodes alone,
        once, before the first learning episode. A stop signal ends it after the update under
        way; the count is saved, and the resumed run does the rest."""
        if self.demos is None or not len(self.demos):
            return
        n = self.args.batch_size + self.args.demo_batch
        with held() as stop:
            while self.pretrained < self.pretrain_updates and not stop.signum:
                self.agent.update(self.demos.sample(n, self.rng), n_demo=n)
                self.pretrained += 1

    def _log(self, episode: int, seed: int, warm: bool, result: Any,
             losses: list[dict[str, float]], bar: Any) -> None:
        recent, n = self.recent, len(self.recent)
        running = {"success_rate": 100.0 * sum(r[0] for r in recent) / n,
                   "collision_rate": 100.0 * sum(r[1] for r in recent) / n,
                   "mean_return": sum(r[2] for r in recent) / n}
        mean_losses = {k: float(np.mean([d[k] for d in losses])) if losses else None
                       for k in self._loss_keys()}
        self.log.row({"episode": episode, "env_seed": seed, "warm_start": warm,
                      "return": result.total_reward, "option_return": result.option_reward,
                      "planner_return": result.planner_reward, "success": result.success,
                      "collision": result.collision, "lane_invasion": result.lane_invasion,
                      "termination": result.termination, "steps": result.steps,
                      "sim_seconds": result.sim_seconds, "epsilon": self.epsilon,
                      "updates": self.agent.updates, **mean_losses, **running})
        wall = time.perf_counter() - self.wall0
        self.log.scalars(episode, {
            "charts/episodic_return": result.total_reward,
            "charts/success_rate": running["success_rate"],
            "charts/collision_rate": running["collision_rate"],
            "charts/mean_return": running["mean_return"], "charts/epsilon": self.epsilon,
            "charts/episode_steps": result.steps,
            "charts/episodes_per_second": (episode + 1 - self.start) / max(wall, 1e-9),
            **{f"losses/{k}": v for k, v in mean_losses.items() if v is not None}})
        bar.set_postfix(success=f"{running['success_rate']:.0f}%",
                        collision=f"{running['collision_rate']:.0f}%",
                        ret=f"{running['mean_return']:.0f}", eps=f"{self.epsilon:.2f}")


def train(a: TrainConfig, scenario: ScenarioConfig | None = None,
          noise_std: float = 0.0, user_fields: Collection[str] = ()) -> dict[str, Any]:
    """Algorithm 1 with these settings, in ``scenario`` (scenario fields over the defaults)
    with observation noise ``noise_std``; ``user_fields``, the fields the user set by name,
    keep their values against the method's own (``method_fields``). Returns a summary; on
    Ctrl-C or SIGTERM, saves and raises ``Interrupted`` (a KeyboardInterrupt)."""
    return Trainer(a, scenario, noise_std, user_fields).run()
