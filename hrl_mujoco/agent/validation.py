"""The validation curve of a training run on scenario files: ``train --scenario FOLDER --split
train --validate-every K``.

Every K episodes the greedy policy of the networks as they are (epsilon 0: agent/greedy.py's
``CheckpointPolicy``, which ``evaluate --checkpoint`` drives) drives each file of the split's
validation part once, in the run's env config with replayed traffic; file j of the part uses
env seed j, so every validation drives the same starts. A row of ``validation.csv`` in the run
folder counts the endings and gives the mean closed-loop planning score (docs/scoring.md; each
episode's ``score`` and ``at_fault`` are the env's record, CommonRoadEnv.episode_record).

The greedy episodes draw nothing from the training's generators, so validating does not move
the training curve. A file whose scene cannot be used is left out (``skipped``, with its
reason), as the training's env leaves out its own.
"""

from __future__ import annotations

import csv
import math
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import write_text
from hrl_mujoco.envs.config import ScenarioConfig

VALIDATION_CSV = "validation.csv"
COLUMNS = ("episode", "files", "goals", "collisions", "at_fault_collisions", "off_road",
           "loss_of_control", "timeouts", "mean_score")
# The record's figures a validation episode keeps (CommonRoadEnv.episode_record).
RECORD_FIELDS = ("scenario_id", "termination", "at_fault", "score")


def validation_config(config: ScenarioConfig) -> ScenarioConfig:
    """The run's env config with the files' recorded traffic replayed."""
    return config.replace(traffic="replay")


def greedy_policy(agent: Any, meta: dict[str, Any]) -> Any:
    """The greedy policy of ``agent``'s online networks, as ``evaluate --checkpoint`` builds
    it from a checkpoint."""
    from hrl_mujoco.agent.greedy import CheckpointPolicy

    return CheckpointPolicy(agent, meta)


def drive_file(env: Any, policy: Any, seed: int) -> dict[str, Any]:
    """One greedy episode in ``env`` (one file) with env seed ``seed``: its record's
    RECORD_FIELDS."""
    from hrl_mujoco.envs.rollout import rollout

    next(rollout(env, policy, [seed]))
    record = env.episode_record()
    return {key: record[key] for key in RECORD_FIELDS}


def validation_row(episode: int, records: list[dict[str, Any]]) -> dict[str, Any]:
    """A row of validation.csv: the episodes trained so far, the files driven, the count of
    each ending, the at-fault collisions and the mean planning score."""
    ends = Counter(r["termination"] for r in records)
    scores = [float(r["score"]) for r in records]
    return {"episode": episode, "files": len(records), "goals": ends["goal"],
            "collisions": ends["collision"],
            "at_fault_collisions": sum(r["at_fault"] is True for r in records),
            "off_road": ends["off_road"],
            "loss_of_control": ends["loss_of_control"] + ends["physics"],
            "timeouts": ends["timeout"],
            "mean_score": math.fsum(scores) / len(scores) if scores else math.nan}


class Validator:
    """The validation part's usable files, with an env for each (``make_env(files)``: the
    trainer's own env factory) built once, here."""

    def __init__(self, make_env: Callable[[list[str]], Any], files: list[str]):
        from hrl_mujoco.envs.commonroad.reader import ScenarioFileError

        self.files: list[str] = []
        self.skipped: list[dict[str, str]] = []
        self.envs: list[Any] = []
        for file in files:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    env = make_env([file])
            except ScenarioFileError as exc:
                self.skipped.append({"file": str(file), "reason": str(exc)})
                continue
            self.files.append(str(file))
            self.envs.append(env)
        if not self.files:
            raise UserError(f"none of the {len(files)} validation files can be used (the "
                            f"first: {self.skipped[0]['reason']}); check the split's folder")
        self.scenario_ids = [env.scenario.scenario_id for env in self.envs]

    def drive(self, policy: Any) -> list[dict[str, Any]]:
        """The greedy records of every file, in order."""
        return [drive_file(env, policy, j) for j, env in enumerate(self.envs)]

    def close_envs(self) -> None:
        """Closes the envs (where the workers drive the files instead)."""
        for env in self.envs:
            env.close()
        self.envs = []


class ValidationLog:
    """validation.csv: rewritten at the start with the rows up to ``kept_until`` (a resumed
    run's last validation), then appended row by row."""

    def __init__(self, out: Path, kept_until: int):
        self.path = out / VALIDATION_CSV
        kept = self._rows_until(kept_until) if kept_until > 0 else []
        write_text(self.path, ",".join(COLUMNS) + "\n" + "".join(ln + "\n" for ln in kept))

    def _rows_until(self, episode: int) -> list[str]:
        remedy = "restore it, or train again into another --out"
        try:
            lines = self.path.read_text().splitlines()
        except FileNotFoundError:
            raise UserError(f"{self.path}: the validation log is missing; {remedy}") from None
        if not lines or lines[0].split(",") != list(COLUMNS):
            raise UserError(f"{self.path}: damaged validation log (its header is not "
                            f"{','.join(COLUMNS)}); {remedy}")
        rows = [next(csv.reader([ln])) for ln in lines[1:]]
        kept = [ln for ln, row in zip(lines[1:], rows) if len(row) == len(COLUMNS)
                and row[0].isdigit() and int(row[0]) <= episode]
        if not kept or int(kept[-1].split(",", 1)[0]) != episode:
            raise UserError(f"{self.path}: damaged validation log (no row at episode "
                            f"{episode}, the checkpoint's last validation); {remedy}")
        return kept

    def row(self, values: dict[str, Any]) -> None:
        text = ",".join(repr(v) if isinstance(v, float) else str(v)
                        for v in (values[c] for c in COLUMNS))
        with open(self.path, "a") as f:
            f.write(text + "\n")
