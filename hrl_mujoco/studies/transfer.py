"""``hrl-mujoco transfer``: train on each vehicle model, evaluate on every model.

A unit is (method, scenario, training model, seed): the agent is trained on that scenario with
that model (a rule method is not trained: its unit is (method, scenario, seed)), and the
greedy policy is then scored on the same scenario with every evaluation model, on the same
seeded episodes as every other unit of that seed. Units run on the table's runner
(hrl_mujoco/studies/runner.py); a finished unit is kept as ``cells/<unit>/cell.json`` with its
policy (policy.pt) and skipped when the command runs again; an interrupted training resumes.

Outputs in DIR (made by hrl_mujoco.eval.transfer_report): transfer.md (the matrix per
scenario with intervals, and where fidelity matters, judged on bootstrap differences),
transfer.csv, heatmaps/<scenario>_<metric>.png and cells.json. ``run_planned`` runs planned
units with any unit function and writes these outputs over any metrics: the same matrix on
CommonRoad scenario files is hrl_mujoco/studies/scenario_transfer.py.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

from hrl_mujoco.agent.methods import METHODS
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import read_json, save_figure, write_json, write_text
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.envs.config import DYNAMICS, ScenarioConfig
from hrl_mujoco.envs.scenarios import scenario_fields
from hrl_mujoco.eval import transfer_report
from hrl_mujoco.studies.cells import GridCell, kept_or_computed, train_or_resume
from hrl_mujoco.studies.runner import Unit, run_units


@dataclasses.dataclass(frozen=True)
class TransferUnit(GridCell):
    method: str
    scenario: str  # a preset name (hrl_mujoco/envs/scenarios.py)
    dynamics: str | None  # the training model; None for a rule
    seed: int

    def labels(self) -> tuple[str, ...]:
        return (self.scenario, self.dynamics or "rule")


@dataclasses.dataclass(frozen=True)
class TransferSettings:
    episodes: int = 2000  # training episodes per unit (warm start included)
    eval_episodes: int = 200  # evaluation episodes per unit and model
    eval_seed: int = 0  # seed s evaluates eval_seed + s * eval_episodes onwards
    evaluate_on: tuple[str, ...] = DYNAMICS  # the evaluation models
    scenario: dict = dataclasses.field(default_factory=dict)  # fields over every preset (--set)


def _scenario(unit: TransferUnit, settings: TransferSettings, dynamics: str) -> dict[str, Any]:
    """The scenario fields of a unit on one model: the preset, the --set fields, the model."""
    return {**scenario_fields(unit.scenario), **settings.scenario, "dynamics": dynamics}


def _overrides(unit: TransferUnit, settings: TransferSettings, dynamics: str) -> dict[str, Any]:
    """... with the method's own fields (direct control), as the env takes them."""
    return {**METHODS[unit.method].env_overrides, **_scenario(unit, settings, dynamics)}


def run_transfer_unit(unit: TransferUnit, settings: TransferSettings, out: str
                      ) -> dict[str, Any]:
    """Train (unless a rule) and evaluate one unit on every evaluation model; kept on disk."""
    from hrl_mujoco.agent.policies import rule_policy
    from hrl_mujoco.envs.lane_change import LaneChangeEnv
    from hrl_mujoco.studies.evaluation import evaluate

    def compute(folder: Path, elapsed) -> dict[str, Any]:
        method = METHODS[unit.method]
        training: dict[str, Any] = {}
        if method.trained:
            policy, training = train_or_resume(
                folder, unit.method, unit.seed, settings.episodes,
                ScenarioConfig.from_overrides(**_scenario(unit, settings, unit.dynamics)))
        evaluations = {}
        for dynamics in settings.evaluate_on:
            config = ScenarioConfig.from_overrides(**_overrides(unit, settings, dynamics))
            if not method.trained:
                policy = rule_policy(method.rule, config)
            evaluations[dynamics] = evaluate(
                lambda c=config: LaneChangeEnv(config=c), policy, settings.eval_episodes,
                settings.eval_seed + unit.seed * settings.eval_episodes, progress=False,
                desc=f"{unit.name} on {dynamics}", detailed=True)
        return {"unit": dataclasses.asdict(unit), "name": unit.name,
                "settings": dataclasses.asdict(settings), "training": training,
                "evaluations": evaluations, "wall_seconds": elapsed()}

    return kept_or_computed(unit, out, "transfer unit", "unit", compute)


def parse_list(flag: str, text: str, known: tuple[str, ...] | list[str]) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    unknown = [x for x in items if x not in known]
    if unknown or not items:
        raise UserError(f"--{flag}: unknown name '{(unknown or [text])[0]}' (known: "
                        f"{', '.join(known)})")
    return list(dict.fromkeys(items))


def plan_units(methods: list[str], dynamics: list[str], scenarios: list[str], seeds: int,
               settings: TransferSettings) -> list[TransferUnit]:
    """Every unit, each combination checked before any work (a combination that cannot run,
    such as direct control on a scenario with another speed limit, is refused here)."""
    units = []
    for scenario in scenarios:
        for method in methods:
            trained_on = dynamics if METHODS[method].trained else [None]
            for d in trained_on:
                unit = TransferUnit(method, scenario, d, 0)
                for model in {d or DYNAMICS[0], *settings.evaluate_on}:
                    try:
                        ScenarioConfig.from_overrides(**_overrides(unit, settings, model))
                    except ValueError as exc:
                        raise UserError(f"{method} on scenario {scenario} with {model}: "
                                        f"{exc}") from None
                units += [dataclasses.replace(unit, seed=s) for s in range(seeds)]
    return units


def run_transfer(out: str, methods: list[str], dynamics: list[str], scenarios: list[str],
                 seeds: int, settings: TransferSettings, runner: str, workers: int,
                 address: str | None, progress: bool, command: str) -> dict[str, Any]:
    folder = out_folder(out)
    units = plan_units(methods, dynamics, scenarios, seeds, settings)
    return run_planned(folder, units, run_transfer_unit, settings, runner, workers, address,
                       progress, command)


def out_folder(out: str) -> Path:
    """``--out`` as a folder; a file there is refused."""
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"--out {folder} is a file, not a folder")
    return folder


def run_planned(folder: Path, units: list[Any], unit_fn: Any, settings: Any, runner: str,
                workers: int, address: str | None, progress: bool, command: str,
                metrics: tuple = transfer_report.METRICS, notes: tuple[str, ...] = ()
                ) -> dict[str, Any]:
    """The planned ``units`` (each ``unit_fn(unit, settings, folder)``, kept under cells/), and
    the matrix over ``metrics`` written into ``folder``; a folder holding a run with other
    settings is refused. ``notes`` are lines added to transfer.md after the settings."""
    folder.mkdir(parents=True, exist_ok=True)
    saved = folder / "transfer.json"
    mine = json_ready(dataclasses.asdict(settings))
    if saved.exists():
        before = read_json(saved, "transfer settings file", "delete it, or use another --out")
        before.pop("provenance", None)  # what made the folder, not a setting
        if before != mine:
            raise UserError(f"{folder} holds a transfer run with other settings {before}; use "
                            f"another --out")
    else:
        write_json(saved, {**mine, "provenance": provenance()})
    kept = any(u.file(folder).exists() for u in units)
    start = time.perf_counter()
    try:
        results = run_units([Unit(u.name, (u, settings, str(folder)), u.file(folder))
                             for u in units], unit_fn, runner, workers, address,
                            progress, desc="transfer")
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
    unit_seconds = sum(r["wall_seconds"] for r in results)  # one core each
    rows = transfer_report.summarise(results, metrics)
    written = [str(write_text(folder / "transfer.md", transfer_report.transfer_markdown(
                   rows, mine, command, unit_seconds, workers, metrics, notes))),
               str(write_text(folder / "transfer.csv",
                              transfer_report.transfer_csv(rows, metrics))),
               str(write_json(folder / "cells.json", {"command": command, "units": results,
                                                      "rows": rows,
                                                      "provenance": provenance(resumed=kept)}))]
    for scenario, key, fig in transfer_report.heatmap_figures(rows, metrics):
        written.append(save_figure(fig, folder / "heatmaps" / f"{scenario}_{key}.png"))
    return {"units": len(results), "wall_seconds": time.perf_counter() - start,
            "unit_seconds": unit_seconds, "files": written}


def json_ready(settings: dict[str, Any]) -> dict[str, Any]:
    """The settings as they read back from JSON (tuples become lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in settings.items()}

