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

``num_envs`` > 1 plays the episodes in rounds in worker processes
(hrl_mujoco/agent/parallel_rollouts.py): every episode of a round acts with the networks of the
round's start and its own exploration generator (``exploration_rng``); then the round is
stored, trained on and logged in episode order. A stop during a round's rollouts drops the
round. ``validate_every`` > 0 drives the greedy policy on validation files whenever the
episodes done pass a multiple of it (hrl_mujoco/agent/validation.py); a stop during it drops
it, and the resumed run validates first.

Run folder (--out): config.json (arguments + scenario), progress.csv (one row per episode),
checkpoint.pt (every --checkpoint-every episodes, at the end, and on Ctrl-C or SIGTERM), tb/
(TensorBoard scalars charts/*, losses/* and validation/*, when tensorboard is installed),
validation.csv and best.pt (with validate_every: the checkpoint of the validation with the
highest mean score so far, the earliest of equals; ``evaluate --checkpoint RUN/best.pt`` drives
it, ``--resume`` continues from checkpoint.pt).

torch and the env are imported inside the functions: the command line imports ``TrainConfig``
from here without paying for torch's import.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from collections import deque
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.agent.exploration import ExplorationPolicy, collect_episode
from hrl_mujoco.agent.methods import METHODS
from hrl_mujoco.agent.parallel_rollouts import EnvRecipe, EpisodeJob, policy_state, training_rounds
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
BEST_FILENAME = "best.pt"  # the checkpoint of the best validation (with validate_every)


def _recorded_versions(config_path: Path) -> dict[str, str]:
    """The library versions a run's config.json recorded ({} for runs from before they were,
    or an unreadable file: the resume itself needs only the checkpoint)."""
    try:
        versions = json.loads(config_path.read_text()).get("versions", {})
    except (OSError, ValueError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in versions.items()} if isinstance(versions, dict) else {}


class Trainer:
    """Algorithm 1, one episode at a time (or in rounds of ``num_envs`` played by worker
    processes). Construction checks everything the user gave and writes nothing until it all
    holds; ``run()`` trains and returns a summary."""

    validation_files: tuple[str, ...] | list[str] = ()  # the files --validate-every drives

    ACTIONS = ("waypoints",)  # the --actions this env has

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
        if a.actions not in self.ACTIONS:
            raise UserError(f"--actions {a.actions} is for scenario files (--scenario): "
                            f"leave it out here")
        self.args, self.spec = a, METHODS[a.method]
        given = scenario or ScenarioConfig()
        config = given.replace(**method_fields(self.spec, given, user_fields),
                               noise_std=noise_std)
        # What a greedy policy of this run needs to rebuild its env (the checkpoint keeps it).
        self.env_overrides: dict[str, Any] = {**config.overrides(), "noise_std": noise_std}
        # What _make_env may read, as it is now: a worker rebuilds the env from it.
        self.env_recipe = EnvRecipe(type(self), dict(vars(self)), config)
        self.env = self._make_env(config)  # loads the gains file
        self.randomized = parse_randomize(a.randomize)
        self.scenario = config.to_dict()
        self.history_length = self.env.config.observation.obs_history
        self.validator = self._validator()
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
        self.validated_at = self.saved_at = 0  # episodes done at the last validation, save
        self.best_validation: dict[str, Any] | None = None  # its episode and mean score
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

    def _validation_extra(self) -> dict[str, Any]:
        """The validation files config.json and the checkpoint hold (none without)."""
        v = self.validator
        return {} if v is None else {"validation_files": v.files,
                                     "validation_ids": v.scenario_ids,
                                     "validation_skipped": v.skipped}

    def _validator(self) -> Any:
        """The validation files' envs (hrl_mujoco/agent/validation.py), or None when the run
        does not validate; UserError for --validate-every without validation files."""
        if not self.args.validate_every:
            return None
        if not self.validation_files:
            raise UserError("--validate-every needs --scenario FOLDER --split train (it drives "
                            "the split's validation part); leave it out or give both")
        from hrl_mujoco.agent.validation import Validator, validation_config

        config = validation_config(self.env.config)
        return Validator(lambda files: self._make_env(config, files=files),
                         list(self.validation_files))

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
            # A setting the checkpoint lacks was added since, and ran at its default then.
            theirs = {**{f.name: f.default for f in dataclasses.fields(TrainConfig)}, **theirs}
            differ = [k for k in mine if k not in RESUME_FREE and theirs[k] != mine[k]]
            if differ:
                shown = ", ".join(f"--{k.replace('_', '-')} {theirs[k]!r} (got {mine[k]!r})"
                                  for k in differ)
                raise UserError(f"{out} was trained with different settings: {shown}")
            # Likewise a scenario field.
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
            self.validated_at, self.saved_at = int(p.get("validated_at", 0)), self.start
            self.best_validation = p.get("best_validation")
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise UserError(f"{self.out / FILENAME} cannot be resumed: "
                            f"{str(exc).strip().splitlines()[0][:160]}") from None
        mine = self._validation_extra().get("validation_ids")
        if ckpt.get("validation_ids") != mine:
            raise UserError(f"{self.out} was validated on {ckpt.get('validation_ids')}, not "
                            f"{mine}; it cannot be resumed with these validation files")

    def save(self, episodes_done: int, filename: str | None = None) -> None:
        """The run's checkpoint (or ``filename`` in the run folder: best.pt)."""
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
                      "recent_return": [r[2] for r in recent], "validated_at": self.validated_at,
                      "best_validation": self.best_validation},
            rng={"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state})
        save_checkpoint(self.out / (filename or FILENAME), {
            **payload, **self._recorded_extra(), **self._validation_extra()})
        if filename is None:
            self.saved_at = episodes_done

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
            **self._recorded_extra(), **self._validation_extra()})
        self.log = RunLog(self.out, self._columns(), self.start,
                          track=dataclasses.asdict(a) if a.track else None)
        if self.validator is not None:
            from hrl_mujoco.agent.validation import ValidationLog

            self.validation_log = ValidationLog(self.out, self.validated_at)
        bar = tqdm(initial=self.start, total=a.episodes, desc=a.method, unit="ep",
                   disable=a.quiet, dynamic_ncols=True)
        self.wall0 = time.perf_counter()
        # Episodes done, and the RNG state at the start of a rollout under way (else None).
        self.done, self.rollout_rng = self.start, None
        self.workers = None
        with stop_signals():
            try:
                if a.num_envs > 1:
                    self.workers = self._start_workers()
                self._validate_if_due()  # one a stop interrupted
                if a.num_envs == 1:
                    for episode in range(self.start, a.episodes):
                        self._train_episode(episode, bar)
                        bar.update()
                        self._validate_if_due()
                else:
                    for episodes in training_rounds(self.start, a.episodes, a.num_envs,
                                                    a.warmup_episodes):
                        self._train_round(episodes, bar)
                        bar.update(len(episodes))
                        self._validate_if_due()
            except KeyboardInterrupt as stop:
                # Mid-rollout, the replay, networks and counters are as the last episode (or
                # round) left them: undo the draws the unfinished episode made (a round's
                # rollouts draw none here). A second signal now is kept and dropped: the save
                # completes.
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
                if self.workers is not None:
                    self.workers.close()
                self.env.close()
                if self.validator is not None:
                    self.validator.close_envs()
        from hrl_mujoco.base.files import relative_paths, write_json

        summary = {"out": str(self.out), "method": a.method, "episodes": a.episodes,
                   "resumed_from": self.start, "updates": self.agent.updates,
                   "epsilon": self.epsilon, "wall_seconds": time.perf_counter() - self.wall0,
                   "update_seconds": self.update_seconds,
                   "running_success_rate": 100.0 * sum(r[0] for r in self.recent)
                   / max(len(self.recent), 1),
                   "checkpoint": str(self.out / FILENAME),
                   **({} if self.best_validation is None else {"best_validation": {
                       **self.best_validation, "checkpoint": str(self.out / BEST_FILENAME)}}),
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

    def _train_round(self, episodes: range, bar: Any) -> None:
        """A round of episodes played at once by the workers, each acting with the networks
        as they are now and its own exploration draws; then, in episode order, stored,
        trained on (the round's steps' updates, after all of them) and logged. A stop
        signal during the rollouts drops the round."""
        a = self.args
        warm = episodes.start < a.warmup_episodes
        if episodes.start == a.warmup_episodes:
            self.recent.clear()  # the running figures measure the learner, not the slot rule
            self._pretrain()
        jobs, eps = [], self.epsilon
        for episode in episodes:  # the epsilons one episode at a time would have
            conditions = (episode_conditions(self.randomized, a.seed, episode)
                          if self.randomized else {})
            jobs.append(EpisodeJob(episode, episode_seed(a.seed, episode), warm, eps,
                                   conditions))
            if not warm and a.epsilon_schedule == "episode":
                eps = max(a.epsilon_min, eps * a.epsilon_decay)
        played = self.workers.play(policy_state(self.agent), jobs)
        with held():  # a stop signal waits until replay, networks, counters and log agree
            for columns, _, _ in played:
                self._store(columns, warm)
            n_steps = sum(len(columns[0]) for columns, _, _ in played)
            losses = [] if warm else self._learn(n_steps)
            for job, (_, result, eps_after) in zip(jobs, played):
                if not warm:  # the epsilon after the episode, as one at a time
                    self.epsilon = (max(a.epsilon_min, job.epsilon * a.epsilon_decay)
                                    if a.epsilon_schedule == "episode" else eps_after)
                self.recent.append((result.success, result.collision, result.total_reward))
                self._log(job.episode, job.seed, warm, result, losses, bar)
            if not warm and a.epsilon_schedule == "step":  # every step of the round decays
                self.epsilon = max(a.epsilon_min, jobs[0].epsilon * a.epsilon_decay ** n_steps)
            self.done = episodes.stop
            if (self.done // a.checkpoint_every > episodes.start // a.checkpoint_every
                    or self.done == a.episodes):
                self.save(self.done)

    def _start_workers(self) -> Any:
        """The rollout workers (hrl_mujoco/agent/parallel_rollouts.py) for this run."""
        from hrl_mujoco.agent.parallel_rollouts import RolloutWorkers, WorkerSpec
        from hrl_mujoco.agent.validation import validation_config

        a = self.args
        spec = WorkerSpec(
            recipe=self.env_recipe, args=a, history=self.history_length,
            hierarchical=self.spec.hierarchical, obs_scale=self.obs_scale, dqn=self.dqn,
            n_options=self.n_options, policy_meta=self._policy_meta(),
            validation_config=(None if self.validator is None
                               else validation_config(self.env.config)))
        if self.validator is not None:
            self.validator.close_envs()  # the workers drive the validation files
        return RolloutWorkers(a.num_envs, spec)

    def _policy_meta(self) -> dict[str, Any]:
        """What the greedy policy of these networks knows of the run (agent/greedy.py)."""
        return {"method": self.args.method, "noise_std": self.env_overrides["noise_std"],
                "env_overrides": self.env_overrides, "history": self.history_length,
                "obs_size": len(self.obs_scale)}

    def _validate_if_due(self) -> None:
        """A validation row when the episodes done have passed a multiple of
        --validate-every since the last one (hrl_mujoco/agent/validation.py). A stop signal
        during it drops it; the resumed run validates first."""
        k = self.args.validate_every
        if self.validator is None or self.done // k <= self.validated_at // k:
            return
        from hrl_mujoco.agent.validation import greedy_policy, validation_row

        if self.workers is not None:
            records = self.workers.validate(policy_state(self.agent), self.validator.files)
        else:
            records = self.validator.drive(greedy_policy(self.agent, self._policy_meta()))
        with held():
            row = validation_row(self.done, records)
            self.validation_log.row(row)
            self.log.scalars(self.done, {
                "validation/mean_score": row["mean_score"],
                "validation/goal_rate": 100.0 * row["goals"] / row["files"]})
            self.validated_at = self.done
            if self._is_best(row["mean_score"]):
                self.best_validation = {"episode": self.done, "mean_score": row["mean_score"]}
                self.save(self.done, BEST_FILENAME)
            if self.saved_at == self.done:  # the checkpoint of this episode: with the row
                self.save(self.done)

    def _is_best(self, mean_score: float) -> bool:
        """Whether a validation's mean score beats every earlier one (a first one counts)."""
        best = self.best_validation
        return not math.isnan(mean_score) and (best is None or mean_score > best["mean_score"])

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
