"""``hrl-mujoco table``: the paper's Table I and Figure 5 over several seeds.

Every (method, noise, seed) is one cell: train (except the slot rule), then evaluate the greedy
policy on the same seeded evaluation episodes as every other cell of that seed. Cells run on the
runner (hrl_mujoco/studies/runner.py); a finished cell is kept as ``cells/<cell>/cell.json`` and
skipped when the command runs again; an interrupted training resumes from its checkpoint.

Outputs in DIR (made by hrl_mujoco.eval.table_report): table.md (mean and 95% confidence
interval per method and noise, the paper's columns plus smoothness columns, the paper's numbers
beside them, the claims checked), table.csv, training_curves.png (Figure 5) and cells.json.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

from hrl_mujoco.agent.methods import METHODS, PAPER_TABLE_I
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import read_json, read_kept, save_figure, write_json, write_text
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.envs.config import NOISE_STD, ScenarioConfig
from hrl_mujoco.eval import table_report
from hrl_mujoco.studies.cells import (
    POLICY_FILE,
    GridCell,
    kept_or_computed,
    train_or_resume,
    warmup_episodes,
)
from hrl_mujoco.studies.runner import Unit, run_units


@dataclasses.dataclass(frozen=True)
class Cell(GridCell):
    method: str
    noise: bool
    seed: int

    def labels(self) -> tuple[str, ...]:
        return ("noise" if self.noise else "clean",)


@dataclasses.dataclass(frozen=True)
class GridSettings:
    episodes: int = 2000  # training episodes per cell (warm start included)
    eval_episodes: int = 200  # evaluation episodes per cell, seeds eval_seed .. + N - 1
    eval_seed: int = 0  # training seeds are >= 2^31, so evaluation scenarios are never trained on
    noise_std: float = NOISE_STD  # observation noise of the noisy rows
    scenario: dict = dataclasses.field(default_factory=dict)  # scenario fields of every cell
    track: bool = False  # log the cells' training to Weights & Biases (not a result setting)


def _cell_policy(cell: Cell, settings: GridSettings, folder: Path
                 ) -> tuple[Any, ScenarioConfig, dict[str, Any], list[dict[str, str]]]:
    """(policy, the scenario it is evaluated in, training summary, training curve) of a cell:
    the rule, or the agent trained (or resumed, or kept as policy.pt) in the cell's folder."""
    from hrl_mujoco.agent.policies import rule_policy
    from hrl_mujoco.agent.run_log import read_progress
    from hrl_mujoco.agent.training import WINDOW

    noise_std = settings.noise_std if cell.noise else 0.0
    method = METHODS[cell.method]
    if not method.trained:
        config = rule_scenario(cell, settings)
        return rule_policy(method.rule, config), config, {}, []
    policy, training = train_or_resume(
        folder, cell.method, cell.seed, settings.episodes,
        ScenarioConfig.from_overrides(**settings.scenario), noise_std, settings.track)
    curve = read_progress(folder / "run")
    training["convergence_episode"] = table_report.convergence_episode(
        curve, warmup_episodes(settings.episodes), WINDOW)
    return policy, ScenarioConfig.from_overrides(**policy.env_overrides), training, curve


def rule_scenario(cell: Cell, settings: GridSettings) -> ScenarioConfig:
    """The scenario a rule cell runs in: the method's fields, the grid's, the cell's noise."""
    return ScenarioConfig.from_overrides(**{
        **METHODS[cell.method].env_overrides, **settings.scenario,
        "noise_std": settings.noise_std if cell.noise else 0.0})


def evaluation_seeds(cell: Cell, settings: GridSettings, eval_seed: int) -> int:
    """The first evaluation seed of a cell: seed s evaluates eval_seed + s * N .. + N - 1
    (N = eval_episodes), below the training seeds (>= 2^31)."""
    return eval_seed + cell.seed * settings.eval_episodes


def run_cell(cell: Cell, settings: GridSettings, out: str) -> dict[str, Any]:
    """Train (unless a rule) and evaluate one cell; the result is also kept on disk."""
    from hrl_mujoco.envs.lane_change import LaneChangeEnv
    from hrl_mujoco.studies.evaluation import evaluate

    def compute(folder: Path, elapsed) -> dict[str, Any]:
        policy, config, training, curve = _cell_policy(cell, settings, folder)
        metrics = evaluate(lambda: LaneChangeEnv(config=config), policy, settings.eval_episodes,
                           evaluation_seeds(cell, settings, settings.eval_seed), progress=False,
                           desc=cell.name, detailed=True)
        metrics["convergence_episode"] = training.get("convergence_episode", math.nan)
        return {"cell": dataclasses.asdict(cell), "name": cell.name,
                "noise_std": config.observation.noise_std,
                "settings": dataclasses.asdict(settings),
                "metrics": metrics, "training": training,
                "wall_seconds": elapsed(),
                "curve": [{k: row[k] for k in ("episode", "success_rate", "mean_return")}
                          for row in curve]}

    return kept_or_computed(cell, out, "cell result", "cell", compute)


def reevaluate_cell(cell: Cell, settings: GridSettings, out: str, eval_seed: int
                    ) -> dict[str, Any]:
    """A finished cell's kept policy (or its rule) scored again on other evaluation seeds,
    without retraining; kept as cells/<cell>/reevaluated_seed<eval_seed>.json."""
    import torch

    from hrl_mujoco.agent.greedy import load_checkpoint_policy
    from hrl_mujoco.agent.policies import rule_policy
    from hrl_mujoco.envs.lane_change import LaneChangeEnv
    from hrl_mujoco.studies.evaluation import evaluate

    torch.set_num_threads(1)
    folder = cell.file(out).parent
    done = folder / f"reevaluated_seed{eval_seed}.json"
    if done.exists() and (kept := read_kept(done, "re-evaluated cell")) is not None:
        return kept
    original = read_json(cell.file(out), "cell result",
                         "run the grid first (without --reevaluate)")
    method = METHODS[cell.method]
    if method.trained:
        policy: Any = load_checkpoint_policy(folder / POLICY_FILE)
        config = ScenarioConfig.from_overrides(**policy.env_overrides)
    else:
        config = rule_scenario(cell, settings)
        policy = rule_policy(method.rule, config)
    metrics = evaluate(lambda: LaneChangeEnv(config=config), policy, settings.eval_episodes,
                       evaluation_seeds(cell, settings, eval_seed), progress=False,
                       desc=cell.name, detailed=True)
    metrics["convergence_episode"] = original["metrics"].get("convergence_episode")
    result = {**original, "metrics": metrics, "reevaluated_eval_seed": eval_seed}
    write_json(done, result)
    return read_json(done, "re-evaluated cell", "delete it to recompute it")


def grid(methods: list[str], seeds: int) -> list[Cell]:
    """Seed by seed: a grid stopped part way holds whole seeds of every row, and the cells of
    one seed (the slowest ones among them) spread over the workers together."""
    return [Cell(m, noise, s) for s in range(seeds) for m in methods for noise in (False, True)]


def parse_methods(text: str) -> list[str]:
    methods = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise UserError(f"--methods: unknown method '{(unknown or [text])[0]}' (known: "
                        f"{', '.join(METHODS)})")
    return methods


def write_outputs(results: list[dict[str, Any]], out: Path, command: str,
                  suffix: str = "", resumed: bool | None = None) -> list[str]:
    rows = table_report.summarise(results, list(METHODS), PAPER_TABLE_I)
    written = [str(write_text(out / f"table{suffix}.md",
                              table_report.table_markdown(rows, results[0]["settings"], command))),
               str(write_text(out / f"table{suffix}.csv", table_report.table_csv(rows))),
               str(write_json(out / f"cells{suffix}.json",
                              {"command": command, "cells": results, "rows": rows,
                               "provenance": provenance(resumed=resumed)}))]
    if not suffix:
        fig = table_report.training_curves_figure(results, list(METHODS))
        if fig is not None:
            written.append(save_figure(fig, out / "training_curves.png"))
    return written


def run_table(out: str, methods: list[str], seeds: int, settings: GridSettings, runner: str,
              workers: int, address: str | None, report_only: bool, progress: bool,
              command: str, reevaluate_seed: int | None = None) -> dict[str, Any]:
    """The grid in ``out``: run what is missing (or only report what is there), then write the
    table. A folder made with other settings is refused."""
    for method in methods:  # every cell's scenario holds, before any cell runs
        try:
            ScenarioConfig.from_overrides(**{**METHODS[method].env_overrides,
                                             **settings.scenario})
        except ValueError as exc:
            raise UserError(f"method {method}: {exc}") from None
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"--out {folder} is a file, not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    saved = folder / "grid.json"
    if saved.exists():  # a rerun must not mix cells made with other settings
        before = read_json(saved, "grid settings file", "delete it, or use another --out")
        # A folder made before a setting existed holds that setting's default.
        before = {**dataclasses.asdict(GridSettings()), **before}
        before.pop("provenance", None)  # what made the folder, not a setting
        mine = dataclasses.asdict(settings)
        before["track"] = mine["track"]  # how a run is logged does not change its results
        if before != mine:
            raise UserError(f"{folder} holds a grid with other settings {before}; use another "
                            f"--out")
    else:
        write_json(saved, {**dataclasses.asdict(settings), "provenance": provenance()})
    cells = grid(methods, seeds)
    kept = any(c.file(folder).exists() for c in cells)
    start = time.perf_counter()
    if reevaluate_seed is not None:
        missing = [c.name for c in cells if not c.file(folder).exists()]
        if missing:
            raise UserError(f"--reevaluate: {len(missing)} cells are not finished in {folder} "
                            f"(first: {missing[0]}); run the grid first")
        units = [Unit(c.name, (c, settings, str(folder), reevaluate_seed),
                      c.file(folder).parent / f"reevaluated_seed{reevaluate_seed}.json")
                 for c in cells]
        try:
            results = run_units(units, reevaluate_cell, runner, workers, address, progress,
                                desc="re-evaluate")
        except RuntimeError as exc:
            raise UserError(str(exc)) from None
        written = write_outputs(results, folder, command,
                                suffix=f"_reevaluated_seed{reevaluate_seed}", resumed=kept)
        return {"cells": len(results), "wall_seconds": time.perf_counter() - start,
                "files": written}
    if report_only:
        finished = [c for c in cells if c.file(folder).exists()]
        if not finished:
            raise UserError(f"--report-only: no finished cells in {folder}")
        results = [run_cell(c, settings, str(folder)) for c in finished]
    else:
        units = [Unit(c.name, (c, settings, str(folder)), c.file(folder)) for c in cells]
        try:
            results = run_units(units, run_cell, runner, workers, address, progress)
        except RuntimeError as exc:
            raise UserError(str(exc)) from None
    written = write_outputs(results, folder, command, resumed=kept)
    return {"cells": len(results), "wall_seconds": time.perf_counter() - start,
            "files": written}
