"""What the grid studies (table, transfer) share: the cell (a method at a seed, placed by the
study's coordinates) and its kept result, the cell's agent trained (or resumed) in its folder
with its greedy weights kept beside it, and the warm-start length of a cell."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hrl_mujoco.agent.checkpoint import FILENAME
from hrl_mujoco.base.files import read_json, read_kept, relative_paths, write_json
from hrl_mujoco.envs.config import ScenarioConfig

POLICY_FILE = "policy.pt"  # a trained cell's greedy weights, small enough to commit


class GridCell:
    """A grid study's unit of work: a method at a seed, placed by the study's own coordinates.
    A study's cell is a frozen dataclass of this shape (its fields are the record kept in
    cell.json) that names its coordinates in ``labels``."""

    method: str
    seed: int

    def labels(self) -> tuple[str, ...]:
        """The study's coordinates of the cell, as they appear in its name."""
        raise NotImplementedError

    @property
    def name(self) -> str:
        return "__".join((self.method, *self.labels(), f"seed{self.seed}"))

    def file(self, out: str | Path) -> Path:
        """The cell's kept result under the study's folder ``out``."""
        return Path(out) / "cells" / self.name / "cell.json"


def kept_or_computed(cell: GridCell, out: str | Path, what: str, noun: str,
                     compute: Callable[[Path, Callable[[], float]], dict[str, Any]]
                     ) -> dict[str, Any]:
    """The cell's result: read from its file when that is there and whole, else
    ``compute(folder, elapsed)`` on one core (``elapsed()``: seconds since the work started),
    kept and read back. ``what`` names the file in messages, ``noun`` the cell."""
    import torch

    torch.set_num_threads(1)  # one core per cell: the runner spreads the grid over the cores
    done = cell.file(out)
    if done.exists() and (kept := read_kept(done, what)) is not None:
        return kept
    folder = done.parent
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    write_json(done, compute(folder, lambda: time.perf_counter() - start))
    return read_json(done, what, f"delete it to recompute the {noun}")


def warmup_episodes(episodes: int) -> int:
    """The paper's 100 warm-start episodes; half the run when a run is shorter (CI grids)."""
    return min(100, episodes // 2)


def train_or_resume(folder: Path, method: str, seed: int, episodes: int,
                    config: ScenarioConfig, noise_std: float = 0.0, track: bool = False,
                    trainer: Callable[..., dict[str, Any]] | None = None
                    ) -> tuple[Any, dict[str, Any]]:
    """The greedy policy of ``method`` trained for ``episodes`` in ``folder``/run (resumed from
    its checkpoint when one is there, skipped when it has trained that long or only the kept
    weights are left), and the training summary ({} when nothing trained). The weights are
    kept as ``folder``/policy.pt. ``trainer(train_config, config, noise_std)`` trains (default
    ``hrl_mujoco.agent.training.train``, the lane-change env)."""
    from hrl_mujoco.agent.checkpoint import export_policy
    from hrl_mujoco.agent.greedy import load_checkpoint_policy
    from hrl_mujoco.agent.training import SUMMARY_NAME, TrainConfig, train

    run, kept = folder / "run", folder / POLICY_FILE
    checkpoint = run / FILENAME
    trained = int(load_checkpoint_policy(run).meta["episode"]) if checkpoint.exists() else 0
    training: dict[str, Any] = {}
    if trained < episodes and (checkpoint.exists() or not kept.exists()):
        training = (trainer or train)(TrainConfig(
            method=method, episodes=episodes, seed=seed, out=str(run),
            resume=checkpoint.exists(), quiet=True, checkpoint_every=max(1, episodes // 10),
            warmup_episodes=warmup_episodes(episodes), track=track), config, noise_std)
    elif trained >= episodes and (run / SUMMARY_NAME).is_file():
        # Trained before, stopped before the evaluation: the training's own record.
        kept_record = read_json(run / SUMMARY_NAME, "training summary",
                                "delete it to keep the cell without its training record")
        training = {**kept_record, "out": str(run), "checkpoint": str(checkpoint)}
    if checkpoint.exists():
        export_policy(checkpoint, kept)  # the weights alone, committed with results
    # Paths relative to the study's folder (``folder`` is <study>/cells/<cell>).
    return load_checkpoint_policy(kept), relative_paths(training, folder.parent.parent)
