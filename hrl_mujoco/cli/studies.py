"""``hrl-mujoco table``, ``sweep`` and ``transfer``: the studies over many cells, run by a local
process pool or Ray (hrl_mujoco/studies/runner.py), each resuming from its results folder."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Literal

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.cli.arguments import ScenarioArgs
from hrl_mujoco.cli.common import check_positive, print_json, scenario_fields
from hrl_mujoco.cli.recording import recorded_command
from hrl_mujoco.cli.scenario_files import is_scenario_file, scenario_paths


@dataclasses.dataclass
class RunnerArgs:
    """Where a study's cells run (hrl_mujoco/studies/runner.py)."""

    runner: Literal["local", "ray"] = arg("local", "local process pool, or Ray tasks")
    address: str | None = arg(None, "Ray cluster address (default: a local Ray runtime)")
    workers: int = arg(0, "cells run in parallel (0: all cores)")


@dataclasses.dataclass
class TableArgs(ScenarioArgs, RunnerArgs):
    """Train and evaluate every (method, noise, seed) in parallel: Table I and Figure 5."""

    out: str | None = arg(None, "results folder; finished cells are kept and skipped",
                          required=True)
    seeds: int = arg(3, "seeds per method and noise setting")
    episodes: int = arg(2000, "training episodes per cell (paper: 2000)")
    eval_episodes: int = arg(200, "evaluation episodes per cell (paper: 200)")
    methods: str = arg("ddqn-pid,hddqn,slot-pid,hddqn-pid,hddqn-pid-lstm",
                       "comma-separated methods (the paper's five)")
    report_only: bool = arg(False, "only summarise the cells already finished in --out")
    track: bool = arg(False, "log the cells' training to Weights & Biases too (offline unless "
                             "WANDB_MODE says otherwise)")
    reevaluate: bool = arg(False, "score the finished cells' kept policies again on other "
                                  "evaluation seeds (--eval-seed), without retraining")
    eval_seed: int = arg(0, "first evaluation seed: cell seed s evaluates eval-seed + "
                            "s * eval-episodes onwards (training seeds are >= 2^31)")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class TransferArgs(RunnerArgs):
    """Train each method on each vehicle model, evaluate every policy on every model."""

    out: str | None = arg(None, "results folder; finished units are kept and skipped",
                          required=True)
    methods: str | None = arg(None, "comma-separated methods (rules are evaluated, not "
                                    "trained; default slot-pid,hddqn-pid-lstm, on scenario "
                                    "files commonroad-rule,hddqn-pid-lstm)")
    dynamics: str = arg("mujoco,single_track,kinematic", "comma-separated vehicle models to "
                                                        "train on")
    evaluate_on: str = arg("mujoco,single_track,kinematic", "comma-separated vehicle models "
                                                            "to evaluate on")
    scenarios: str = arg("paper", "comma-separated scenario presets (paper, dense, urban50, "
                                  "wet, icy), or CommonRoad scenario files (FILE.xml, a "
                                  "folder, A.xml,B.xml): one matrix across them")
    seeds: int = arg(3, "seeds per method, scenario and model")
    episodes: int = arg(2000, "training episodes per unit (paper: 2000)")
    eval_episodes: int = arg(200, "evaluation episodes per unit and model (paper: 200)")
    eval_seed: int = arg(0, "first evaluation seed: unit seed s evaluates eval-seed + "
                            "s * eval-episodes onwards (training seeds are >= 2^31)")
    set: list[str] | None = arg(None, "FIELD=VALUE (repeatable): a scenario field for every "
                                      "unit, e.g. noise_std=0.1")
    vehicle: str = arg("default", "vehicle: default, ford_escort, bmw_320i, vw_vanagon, or a "
                                  ".json/.toml file of vehicle fields")
    controller: str | None = arg(None, "waypoint tracker of every unit: pid or mpc (default: "
                                       "each method's)")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class SweepArgs(ScenarioArgs, RunnerArgs):
    """Evaluate policies over every combination of physics and sensing conditions."""

    out: str | None = arg(None, "results folder; finished points are kept", required=True)
    param: list[str] | None = arg(None, "NAME=V1,V2,... (repeatable), e.g. "
                                         "tyre_friction=1,0.7,0.4", required=True)
    method: Literal["slot-pid", "slot-direct", "slot-mpc", "none"] = arg(
        "slot-pid", "rule policy to include ('none': only --checkpoint runs)")
    checkpoint: list[str] | None = arg(None, "a trained run folder (repeatable)")
    policy: list[str] | None = arg(None, "an outside policy, module:callable or sb3:PATH.zip "
                                         "(repeatable)")
    episodes: int = arg(100, "seeded evaluation episodes per point")
    seed: int = arg(0, "seed of the first evaluation episode")
    quiet: bool = arg(False, "no progress bar")


def _check_eval_seeds(a: Any) -> None:
    """A grid's evaluation seeds (eval_seed + seed * eval_episodes onwards) below 2^31."""
    if a.eval_seed < 0 or a.eval_seed + a.seeds * a.eval_episodes > 2 ** 31:
        raise UserError("--eval-seed must keep the evaluation seeds in [0, 2^31): training "
                        "seeds are above")


def _check_runner(a: RunnerArgs) -> None:
    if a.workers < 0:
        raise UserError(f"--workers must be >= 0, got {a.workers}")
    if a.address and a.runner != "ray":
        raise UserError("--address needs --runner ray")


def cmd_table(a: TableArgs) -> int:
    from hrl_mujoco.studies.table import GridSettings, parse_methods, run_table

    for name in ("seeds", "episodes", "eval_episodes"):
        check_positive(name, getattr(a, name))
    _check_runner(a)
    methods = parse_methods(a.methods)
    _check_eval_seeds(a)
    if a.reevaluate and a.eval_seed == 0:
        raise UserError("--reevaluate needs --eval-seed other than the grid's own (0)")
    if a.reevaluate and a.report_only:
        raise UserError("--reevaluate and --report-only exclude each other")
    settings = GridSettings(episodes=a.episodes, eval_episodes=a.eval_episodes,
                            eval_seed=0 if a.reevaluate else a.eval_seed,
                            scenario=scenario_fields(a), track=a.track)
    summary = run_table(a.out, methods, a.seeds, settings, a.runner,  # type: ignore[arg-type]
                        a.workers or os.cpu_count() or 1, a.address, a.report_only,
                        not a.quiet, recorded_command(),
                        reevaluate_seed=a.eval_seed if a.reevaluate else None)
    print_json(summary)
    print(Path(summary["files"][0]).read_text())
    return 0


def cmd_transfer(a: TransferArgs) -> int:
    from hrl_mujoco.agent.methods import METHODS
    from hrl_mujoco.envs.config import DYNAMICS
    from hrl_mujoco.envs.scenarios import PRESETS, parse_set
    from hrl_mujoco.studies.transfer import TransferSettings, parse_list, run_transfer

    files = is_scenario_file(a.scenarios)
    for name in ("seeds", "episodes", "eval_episodes"):
        check_positive(name, getattr(a, name))
    _check_runner(a)
    _check_eval_seeds(a)
    if files:
        from hrl_mujoco.studies.scenario_transfer import DEFAULT_METHODS, parse_methods

        methods = parse_methods(a.methods or DEFAULT_METHODS)
    else:
        methods = parse_list("methods", a.methods or "slot-pid,hddqn-pid-lstm", list(METHODS))
    dynamics = parse_list("dynamics", a.dynamics, DYNAMICS)
    evaluate_on = parse_list("evaluate-on", a.evaluate_on, DYNAMICS)
    scenarios = [] if files else parse_list("scenarios", a.scenarios, list(PRESETS))
    fields = parse_set(a.set or [])
    if a.vehicle != "default":
        fields["vehicle"] = a.vehicle
    if a.controller is not None:
        fields["controller"] = a.controller
    for name, flag in (("dynamics", "--dynamics (or --evaluate-on)"),
                       ("scenario", "--scenarios")):
        if name in fields:
            raise UserError(f"--set {name}=...: use {flag}")
    if files:
        from hrl_mujoco.studies.scenario_transfer import run_scenario_transfer

        summary = run_scenario_transfer(
            a.out, methods, dynamics, scenario_paths(a.scenarios), a.seeds,  # type: ignore[arg-type]
            {"episodes": a.episodes, "eval_episodes": a.eval_episodes,
             "eval_seed": a.eval_seed, "evaluate_on": tuple(evaluate_on), "scenario": fields},
            a.runner, a.workers or os.cpu_count() or 1, a.address, not a.quiet, recorded_command())
        print_json(summary)
        print(Path(summary["files"][0]).read_text())
        return 0
    settings = TransferSettings(episodes=a.episodes, eval_episodes=a.eval_episodes,
                                eval_seed=a.eval_seed, evaluate_on=tuple(evaluate_on),
                                scenario=fields)
    workers = a.workers or os.cpu_count() or 1
    summary = run_transfer(a.out, methods, dynamics, scenarios, a.seeds, settings,  # type: ignore[arg-type]
                           a.runner, workers, a.address, not a.quiet, recorded_command())
    print_json(summary)
    print(Path(summary["files"][0]).read_text())
    return 0


def cmd_sweep(a: SweepArgs) -> int:
    from hrl_mujoco.studies.sweep import parse_param, run_sweep

    check_positive("episodes", a.episodes)
    _check_runner(a)
    params = [parse_param(p) for p in a.param or []]  # ValueError names the bad one
    policies = (([] if a.method == "none" else [a.method]) + list(a.checkpoint or [])
                + list(a.policy or []))
    if not policies:
        raise UserError("nothing to sweep: give --checkpoint DIR or --policy, or leave --method "
                        "slot-pid")
    summary = run_sweep(a.out, policies, params, a.episodes, a.seed,  # type: ignore[arg-type]
                        scenario_fields(a), a.runner, a.workers or os.cpu_count() or 1,
                        a.address, not a.quiet, recorded_command())
    print_json(summary)
    print((Path(a.out) / "sweep.md").read_text())  # type: ignore[arg-type]
    return 0
