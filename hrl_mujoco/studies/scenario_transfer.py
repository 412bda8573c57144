"""``hrl-mujoco transfer --scenarios FILE.xml|FOLDER|A.xml,B.xml``: the transfer matrix on
CommonRoad scenario files.

A unit is (method, files, training model, seed), as in hrl_mujoco/studies/transfer.py: a
trained method's agent is trained across the files on that model (``ScenarioTrainer``,
hrl_mujoco/agent/scenario_training.py; each training episode's seed draws its file), and its
greedy policy, or the CommonRoad rule (``commonroad-rule``, not trained), is then scored on
every evaluation model over the same files and episode seeds (``evaluate_scenarios``: episode
k of unit seed s has seed ``eval_seed + s * eval_episodes + k``, which draws its file). The
units, their kept cells, the resumption and the outputs are transfer.py's (``run_planned``),
the matrix over goal, collision, off-road and loss-of-control rates and the RMS jerk
(``SCENARIO_METRICS`` of hrl_mujoco/eval/transfer_report.py).
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Any

from hrl_mujoco.agent.methods import METHODS
from hrl_mujoco.agent.scenario_training import (
    MPC_METHOD,
    PID_METHODS,
    REFUSED,
    check_scenario_training,
)
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs.config import DYNAMICS, ScenarioConfig
from hrl_mujoco.eval import transfer_report
from hrl_mujoco.studies.cells import kept_or_computed, train_or_resume
from hrl_mujoco.studies.transfer import TransferUnit, out_folder, run_planned

RULE = "commonroad-rule"  # the rule of scenario files, evaluated, not trained
FILE_METHODS = (RULE, *PID_METHODS)  # the transfer study compares the PID-tracked methods
DEFAULT_METHODS = f"{RULE},hddqn-pid-lstm"


@dataclasses.dataclass(frozen=True)
class ScenarioTransferSettings:
    files: tuple[str, ...]  # the scenario files, in the order the episodes' seeds draw them
    scenario_ids: tuple[str, ...]
    episodes: int = 2000  # training episodes per unit (warm start included)
    eval_episodes: int = 200  # evaluation episodes per unit and model
    eval_seed: int = 0  # seed s evaluates eval_seed + s * eval_episodes onwards
    evaluate_on: tuple[str, ...] = DYNAMICS  # the evaluation models
    scenario: dict = dataclasses.field(default_factory=dict)  # testbed fields (--set, vehicle)


def files_label(specs: list[str]) -> str:
    """The matrix's scenario name: the folder's or file's name for one, else ``files``."""
    return Path(specs[0]).stem if len(specs) == 1 else "files"


def read_files(specs: list[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The files the specs name and their scenario ids; a bad file is a ScenarioFileError
    (a ValueError naming the file and the problem)."""
    from hrl_mujoco.envs.commonroad.reader import read_scenario, scenario_files

    files = tuple(str(p) for p in scenario_files(specs))
    with warnings.catch_warnings():  # the ignored elements: evaluate and bench list them
        warnings.simplefilter("ignore")
        ids = tuple(read_scenario(p).scenario_id for p in files)
    return files, ids


def _config(unit: TransferUnit, settings: ScenarioTransferSettings, dynamics: str,
            own: bool = False) -> ScenarioConfig:
    """The testbed's fields of a unit on one model; with ``own`` the method's fields too (as
    the trainer sets them), which the evaluation of its policy runs with."""
    method = {} if unit.method == RULE or not own else METHODS[unit.method].env_overrides
    return ScenarioConfig.from_overrides(**{**method, **settings.scenario,
                                            "dynamics": dynamics})


def run_scenario_transfer_unit(unit: TransferUnit, settings: ScenarioTransferSettings,
                               out: str) -> dict[str, Any]:
    """Train (unless the rule) across the files and evaluate on every evaluation model; kept
    on disk as transfer.py's units are."""
    from hrl_mujoco.agent.scenario_training import train_scenarios
    from hrl_mujoco.studies.commonroad_study import evaluate_scenarios

    files = list(settings.files)

    def trainer(a: Any, config: ScenarioConfig, noise_std: float) -> dict[str, Any]:
        return train_scenarios(a, files, config, noise_std)

    def compute(folder: Path, elapsed) -> dict[str, Any]:
        policy, training = None, {}
        if unit.method != RULE:
            policy, training = train_or_resume(
                folder, unit.method, unit.seed, settings.episodes,
                _config(unit, settings, str(unit.dynamics)), trainer=trainer)
        evaluations = {}
        for dynamics in settings.evaluate_on:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                evaluations[dynamics] = evaluate_scenarios(
                    files, settings.eval_episodes,
                    settings.eval_seed + unit.seed * settings.eval_episodes,
                    _config(unit, settings, dynamics, own=True), progress=False,
                    policy=policy, label=unit.method)
        return {"unit": dataclasses.asdict(unit), "name": unit.name,
                "settings": dataclasses.asdict(settings), "training": training,
                "evaluations": evaluations, "wall_seconds": elapsed()}

    return kept_or_computed(unit, out, "transfer unit", "unit", compute)


def parse_methods(text: str) -> list[str]:
    """``--methods`` on scenario files; a method that cannot run on them is refused in one
    line (UserError)."""
    methods = [x.strip() for x in text.split(",") if x.strip()]
    if not methods:
        raise UserError(f"--methods: no method in '{text}'")
    check_methods(methods)
    return list(dict.fromkeys(methods))


def check_methods(methods: list[str]) -> None:
    """A method that cannot run on scenario files, refused in one line (UserError)."""
    for m in methods:
        if m in REFUSED:
            raise UserError(f"--methods {m} cannot train on scenario files: {REFUSED[m]}; use "
                            f"{RULE} or one of {', '.join(PID_METHODS)}")
        if m == MPC_METHOD:
            raise UserError(f"--methods {m} cannot train in the transfer study, which compares "
                            f"the PID-tracked methods (train --scenario trains it); use {RULE} "
                            f"or one of {', '.join(PID_METHODS)}")
        if m not in FILE_METHODS:
            raise UserError(f"--methods: unknown name '{m}' on scenario files (known: "
                            f"{', '.join(FILE_METHODS)})")


def plan_scenario_units(methods: list[str], dynamics: list[str], label: str, seeds: int,
                        settings: ScenarioTransferSettings) -> list[TransferUnit]:
    """Every unit, each combination checked before any work."""
    from hrl_mujoco.agent.training import TrainConfig

    check_methods(methods)
    units = []
    for method in methods:
        trained_on: list[str | None] = [None] if method == RULE else list(dynamics)
        for d in trained_on:
            unit = TransferUnit(method, label, d, 0)
            for model in {d or DYNAMICS[0], *settings.evaluate_on}:
                try:
                    config = _config(unit, settings, model)
                except ValueError as exc:
                    raise UserError(f"{method} on scenario files with {model}: {exc}") from None
                if method != RULE:
                    a = TrainConfig(method=method, out="-")  # type: ignore[arg-type]
                    check_scenario_training(a, config.replace(**METHODS[method].env_overrides),
                                            0.0)
            units += [dataclasses.replace(unit, seed=s) for s in range(seeds)]
    return units


def run_scenario_transfer(out: str, methods: list[str], dynamics: list[str], specs: list[str],
                          seeds: int, settings: dict[str, Any], runner: str, workers: int,
                          address: str | None, progress: bool, command: str) -> dict[str, Any]:
    """The matrix on the files ``specs`` name; ``settings`` are ScenarioTransferSettings's
    fields other than the files. Every file is read and every unit checked before anything
    is written."""
    folder = out_folder(out)
    files, ids = read_files(specs)
    full = ScenarioTransferSettings(files=files, scenario_ids=ids, **settings)
    units = plan_scenario_units(methods, dynamics, files_label(specs), seeds, full)
    notes = (f"Scenario files ({len(files)}): " + ", ".join(
        f"{i} ({f})" for i, f in zip(ids, files)) + ".",)
    return run_planned(folder, units, run_scenario_transfer_unit, full, runner, workers,
                       address, progress, command, transfer_report.SCENARIO_METRICS, notes)
