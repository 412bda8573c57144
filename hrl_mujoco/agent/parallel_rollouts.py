"""Training episodes played in worker processes: ``train --num-envs N`` with N > 1.

The episodes go in rounds of up to N (``training_rounds``). Each worker is a spawned process
with torch on one thread and its own copy of the run's env, built once by the trainer's own
``_make_env`` and ``_warm_policy`` (``EnvRecipe``: the trainer's class and the attributes it
held when it built its env, so a subclass's env is built the same way). Per round the main
process sends every worker the online networks' weights and one episode; the worker plays it
and sends back its transitions and record. The main process keeps the replay, the updates and
the log. A worker's episode depends on its job alone (env seed, epsilon, warm start, the
exploration draws of ``exploration_rng(seed, episode)``), never on which worker plays it or
when. Workers ignore SIGINT and SIGTERM (Ctrl-C, or a scheduler's kill, may reach the whole
process group; the main process stops, saves and ends them): they end when asked, when the
main process's end closes their pipe, or killed by it midway through a round.

Validation (hrl_mujoco/agent/validation.py) spreads its files over the same workers: file j of
the validation part goes to worker j mod N, which builds that file's env once, the first time.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import signal
import traceback
from collections.abc import Iterator
from typing import Any

import numpy as np

from hrl_mujoco.agent.training_config import TrainConfig, exploration_rng
from hrl_mujoco.base.interrupts import STOP_SIGNALS
from hrl_mujoco.envs.config import ScenarioConfig


def training_rounds(start: int, stop: int, n: int, warmup: int) -> Iterator[range]:
    """The rounds of episodes ``start`` to ``stop - 1``: the warm-start episodes in rounds of
    ``n`` from episode 0, the learning episodes in rounds of ``n`` from episode ``warmup``
    (no round holds both), the last cut at ``stop``. A run resumed at a round's end plays the
    rounds an uninterrupted one plays."""
    episode = start
    while episode < stop:
        origin = 0 if episode < warmup else warmup
        end = origin + ((episode - origin) // n + 1) * n
        if episode < warmup:
            end = min(end, warmup)
        yield range(episode, min(end, stop))
        episode = min(end, stop)


def policy_state(agent: Any) -> dict[str, dict[str, np.ndarray]]:
    """The online networks' weights as numpy arrays (copies: pickled through a pipe)."""
    return {name: {k: v.detach().cpu().numpy().copy() for k, v in level.online.state_dict().items()}
            for name, level in agent.levels.items()}


def load_policy_arrays(agent: Any, state: dict[str, dict[str, np.ndarray]]) -> None:
    import torch

    agent.load_policy_state({name: {k: torch.from_numpy(v) for k, v in level.items()}
                             for name, level in state.items()})


@dataclasses.dataclass(frozen=True)
class EnvRecipe:
    """How a worker builds the run's env and warm-start policy: the trainer's ``_make_env``
    and ``_warm_policy``, called on a bare instance of ``trainer_class`` holding
    ``attributes`` (what the trainer held when it built its own env)."""

    trainer_class: type
    attributes: dict[str, Any]
    config: ScenarioConfig  # the run's env config (``_make_env``'s argument)

    def builder(self) -> Any:
        builder = object.__new__(self.trainer_class)
        builder.__dict__.update(self.attributes)
        return builder


@dataclasses.dataclass(frozen=True)
class WorkerSpec:
    """Everything a worker needs, picklable."""

    recipe: EnvRecipe
    args: TrainConfig
    history: int  # observations in the networks' input
    hierarchical: bool
    obs_scale: np.ndarray
    dqn: Any  # DQNConfig
    n_options: int
    policy_meta: dict[str, Any]  # the greedy policy's (agent/greedy.py CheckpointPolicy)
    validation_config: ScenarioConfig | None  # the validation episodes' env config


@dataclasses.dataclass(frozen=True)
class EpisodeJob:
    """One training episode to play."""

    episode: int
    seed: int  # its env seed (episode_seed)
    warm: bool  # acted by the warm-start policy
    epsilon: float  # at its start
    conditions: dict[str, float]  # drawn conditions (train --randomize), {} without


def _serve(conn: Any, spec: WorkerSpec) -> None:
    """A worker process: builds its env and networks, then answers until ``close``."""
    for stop in STOP_SIGNALS:  # the main process stops, saves and ends the workers
        signal.signal(stop, signal.SIG_IGN)
    try:
        worker = _Worker(spec)
    except BaseException:  # noqa: BLE001  (any failure: the main process raises it)
        conn.send(("error", traceback.format_exc()))
        conn.close()
        return
    conn.send(("ok", None))
    while True:
        try:
            command, payload = conn.recv()
        except (EOFError, OSError):  # the main process went away
            break
        if command == "close":
            break
        try:
            state, work = payload
            load_policy_arrays(worker.agent, state)
            answer = ("ok", worker.play(work) if command == "play" else worker.validate(work))
        except Exception:  # noqa: BLE001
            answer = ("error", traceback.format_exc())
        try:
            conn.send(answer)
        except (BrokenPipeError, OSError):  # the main process went away meanwhile
            break
    worker.close()
    conn.close()


class _Worker:
    """A worker's env, warm-start policy, networks and validation envs."""

    def __init__(self, spec: WorkerSpec):
        from hrl_mujoco.base.triton_guard import load_triton_isolated

        load_triton_isolated()
        import torch

        from hrl_mujoco.agent.dqn import make_agent

        torch.set_num_threads(1)
        torch.use_deterministic_algorithms(True)
        self.spec = spec
        self.builder = spec.recipe.builder()
        self.env = self.builder._make_env(spec.recipe.config)
        self.warm_policy = self.builder._warm_policy(self.env)
        self.agent = make_agent(spec.hierarchical, spec.obs_scale, spec.history, spec.dqn,
                                trainable=False, n_options=spec.n_options)
        self.validation_envs: dict[str, Any] = {}

    def play(self, job: EpisodeJob) -> tuple[list[np.ndarray], Any, float]:
        from hrl_mujoco.agent.exploration import ExplorationPolicy, collect_episode
        from hrl_mujoco.agent.history import History

        a = self.spec.args
        if job.conditions:
            self.env.set_conditions(**job.conditions)
        policy = ExplorationPolicy(a, self.env.config, self.agent, self.warm_policy,
                                   exploration_rng(a.seed, job.episode), job.epsilon,
                                   History(self.spec.history), job.warm)
        columns, result = collect_episode(self.env, policy, job.seed)
        return columns, result, policy.epsilon

    def validate(self, files: list[tuple[int, str]]) -> list[dict[str, Any]]:
        from hrl_mujoco.agent.validation import drive_file, greedy_policy

        policy = greedy_policy(self.agent, self.spec.policy_meta)
        records = []
        for index, file in files:
            if file not in self.validation_envs:
                self.validation_envs[file] = self.builder._make_env(
                    self.spec.validation_config, files=[file])
            records.append(drive_file(self.validation_envs[file], policy, index))
        return records

    def close(self) -> None:
        for env in (self.env, *self.validation_envs.values()):
            env.close()


class RolloutWorkers:
    """``n`` worker processes (module docstring); ``close()`` ends them."""

    def __init__(self, n: int, spec: WorkerSpec):
        ctx = mp.get_context("spawn")
        self.conns: list[Any] = []
        self.procs: list[Any] = []
        self.busy: set[int] = set()
        try:
            for i in range(n):
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(child, spec), daemon=True,
                                   name=f"hrl-mujoco-rollouts-{i}")
                proc.start()
                child.close()
                self.conns.append(parent)
                self.procs.append(proc)
                self.busy.add(i)
            for i in range(n):
                self._answer(i)
        except BaseException:
            self.close()
            raise

    def _answer(self, i: int) -> Any:
        try:
            status, value = self.conns[i].recv()
        except EOFError:
            raise RuntimeError(f"rollout worker {i} ended unexpectedly "
                               f"(exit code {self.procs[i].exitcode})") from None
        self.busy.discard(i)
        if status == "error":
            raise RuntimeError(f"rollout worker {i} failed:\n{value}")
        return value

    def _send(self, i: int, command: str, payload: Any) -> None:
        self.busy.add(i)
        self.conns[i].send((command, payload))

    def play(self, state: dict[str, Any], jobs: list[EpisodeJob]) -> list[Any]:
        """Job k on worker k (at most one each): (columns, record, epsilon after) per job,
        in job order."""
        if len(jobs) > len(self.conns):
            raise ValueError(f"{len(jobs)} episodes for {len(self.conns)} workers")
        for i, job in enumerate(jobs):
            self._send(i, "play", (state, job))
        return [self._answer(i) for i in range(len(jobs))]

    def validate(self, state: dict[str, Any], files: list[str]) -> list[dict[str, Any]]:
        """The greedy policy's record of each file (file j on worker j mod n), in file
        order."""
        n = len(self.conns)
        shares = {i: [(j, f) for j, f in enumerate(files) if j % n == i] for i in range(n)}
        for i, share in shares.items():
            if share:
                self._send(i, "validate", (state, share))
        records: dict[int, dict[str, Any]] = {}
        for i, share in shares.items():
            if share:
                records.update(zip((j for j, _ in share), self._answer(i)))
        return [records[j] for j in range(len(files))]

    def close(self) -> None:
        """Idle workers are asked to end; busy ones (a round stopped midway) killed."""
        for i, (conn, proc) in enumerate(zip(self.conns, self.procs)):
            if i not in self.busy and proc.is_alive():
                try:
                    conn.send(("close", None))
                except (BrokenPipeError, OSError):
                    pass
        for i, (conn, proc) in enumerate(zip(self.conns, self.procs)):
            proc.join(timeout=10.0 if i not in self.busy else 0.0)
            if proc.is_alive():
                proc.kill()
                proc.join()
            conn.close()
        self.conns, self.procs, self.busy = [], [], set()
