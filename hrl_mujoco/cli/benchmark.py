"""``hrl-mujoco benchmark``: a set of CommonRoad scenario files, every file once per vehicle
model and traffic mode, in parallel and resumably (hrl_mujoco/studies/benchmark.py)."""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path
from typing import Literal

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg


@dataclasses.dataclass
class BenchmarkArgs:
    """Drive a set of CommonRoad files once per model and traffic mode: records and tables."""

    scenario: str | None = arg(None, "a folder of CommonRoad .xml files, a file, or a "
                                     "comma-separated list", required=True)
    out: str | None = arg(None, "results folder; finished units are kept and skipped",
                          required=True)
    method: str | None = arg(
        None, "the policy (without --checkpoint): pdm-planner, the planner of PDM-Closed's "
              "kind (docs/planner.md; the default), or commonroad-rule")
    checkpoint: str | None = arg(None, "a run trained on scenario files (hrl-mujoco train "
                                       "--scenario ... --out DIR) instead of the rule")
    safety_layer: bool = arg(False, "with --checkpoint of a run trained with --actions "
                                    "proposals: drive the first of its ranked actions the "
                                    "planner's forecast finds safe (agent/safety_layer.py)")
    dynamics: str = arg("mujoco,single_track,kinematic", "comma-separated vehicle models; "
                                                        "the first is the fidelity list's "
                                                        "reference")
    traffic: str = arg("replay", "comma-separated traffic modes: replay (the recorded "
                                 "obstacles), reactive")
    runner: Literal["local", "ray"] = arg("local", "local process pool, or Ray tasks")
    address: str | None = arg(None, "Ray cluster address (default: a local Ray runtime)")
    workers: int = arg(0, "units run in parallel (0: all cores)")
    strict: bool = arg(False, "stop (exit 2, nothing written) at a file that cannot be read, "
                              "instead of skipping it")
    seed: int = arg(0, "every file's episode seed")
    vehicle: str = arg("default", "vehicle: default, ford_escort, bmw_320i, vw_vanagon, or a "
                                  ".json/.toml file of vehicle fields")
    set: list[str] | None = arg(None, "FIELD=VALUE (repeatable): a scenario field of every "
                                      "unit, e.g. tyre_friction=0.7")
    quiet: bool = arg(False, "no progress bar")


def _choices(flag: str, value: str, allowed: tuple[str, ...]) -> tuple[str, ...]:
    """A comma-separated flag's values, each one of ``allowed``, none twice."""
    items = tuple(v.strip() for v in value.split(","))
    for v in items:
        if v not in allowed:
            raise UserError(f"--{flag}: unknown value '{v}' (choose from {', '.join(allowed)})")
    if len(set(items)) != len(items):
        raise UserError(f"--{flag}: a value given twice in '{value}'")
    return items


def cmd_benchmark(a: BenchmarkArgs) -> int:
    from hrl_mujoco.base.provenance import code_version
    from hrl_mujoco.cli.scenario_files import is_scenario_file, scenario_paths
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, scenario_files
    from hrl_mujoco.envs.config import DYNAMICS, ScenarioConfig
    from hrl_mujoco.envs.scenarios import parse_set
    from hrl_mujoco.studies.benchmark import (
        METHOD,
        TRAFFIC_MODES,
        BenchmarkSettings,
        check_files,
        check_folder,
        earlier_code_version,
        run_benchmark,
    )
    from hrl_mujoco.studies.benchmark_unit import LEVELS_METHOD, PLANNER_METHOD

    out = Path(a.out)  # type: ignore[arg-type]
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    models = _choices("dynamics", a.dynamics, tuple(DYNAMICS))
    traffic = _choices("traffic", a.traffic, TRAFFIC_MODES)
    if a.workers < 0:
        raise UserError(f"--workers must be >= 0, got {a.workers}")
    if a.address and a.runner != "ray":
        raise UserError("--address needs --runner ray")
    if not is_scenario_file(a.scenario):  # type: ignore[arg-type]
        raise UserError(f"--scenario {a.scenario}: not a CommonRoad .xml file, a folder or a "
                        f"list of them")
    try:
        files = [str(f) for f in scenario_files(scenario_paths(a.scenario))]  # type: ignore[arg-type]
    except ScenarioFileError as exc:
        raise UserError(str(exc)) from None
    fields = parse_set(a.set or [])
    for name, flag in (("dynamics", "--dynamics"), ("traffic", "--traffic")):
        if name in fields:
            raise UserError(f"--set {name}=...: use {flag}")
    if a.vehicle != "default":
        fields["vehicle"] = a.vehicle
    config = ScenarioConfig.from_overrides(**fields)  # a bad field or value: one line, now
    if a.method not in (None, PLANNER_METHOD, LEVELS_METHOD, METHOD):
        raise UserError(f"--method {a.method}: give {PLANNER_METHOD} (the default), "
                        f"{LEVELS_METHOD} or {METHOD}")
    method = a.method or PLANNER_METHOD
    if a.checkpoint and a.method:
        raise UserError(f"--method {a.method} and --checkpoint: give one of them")
    if a.safety_layer and not a.checkpoint:
        raise UserError("--safety-layer needs --checkpoint RUN (a run trained with --actions "
                        "proposals): give one or leave it out")
    if a.checkpoint:
        from hrl_mujoco.agent.policies import load_policy

        method = load_policy(a.checkpoint, config, scenario_files=True,  # a bad run: one line
                             safety_layer=a.safety_layer)[0]
    settings = BenchmarkSettings(models, traffic, fields, a.seed,
                                 str(Path(a.checkpoint).resolve()) if a.checkpoint else None,
                                 method, a.safety_layer)
    check_folder(out, settings)
    earlier = earlier_code_version(out)
    if earlier is not None and earlier != code_version():
        print(f"benchmark: --out {out} holds units made at {earlier}, and this code is "
              f"{code_version()}: they are kept as they are and only the missing units run "
              f"(use another --out to run every unit again)", file=sys.stderr)
    if a.strict:
        check_files(files)
    summary = run_benchmark(files, out, settings, a.runner, a.workers or os.cpu_count() or 1,
                            a.address, progress=not a.quiet)
    print((out / "table.md").read_text(), end="")
    fidelity = summary["fidelity"]
    print(f"benchmark: {summary['files']} files x {len(models)} models x {len(traffic)} "
          f"traffic modes = {summary['records']} records ({len(summary['skipped'])} files "
          f"skipped, {len(summary['failed'])} runs failed); {fidelity['files']} files in the "
          f"fidelity list ({out / 'fidelity.md'}); wrote {out / 'records.jsonl'}, "
          f"{out / 'records.csv'}, {out / 'table.md'}, {out / 'summary.json'} (its "
          f"provenance: the wall time)", file=sys.stderr)
    return 0
