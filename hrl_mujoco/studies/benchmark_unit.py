"""One unit of a benchmark run: one scenario file driven once by one vehicle model under one
traffic mode, its record kept atomically in the unit's file (and its CommonRoad solution file
beside the others of its model and traffic mode).

A unit whose file exists is read, not run again: a killed benchmark continues where it was
(a scenario file whose content changed since is driven again).
The record is CommonRoadEnv.episode_record's fields (lists of per-solve times left out) with
the file, its family, the model, the traffic mode, the method, the seed, the file's time step
``dt``, the step count, KS / ST feasibility (None without commonroad_dc), the solution file
(relative to the benchmark's folder), ``trace``: the ego at the file's time steps
(CommonRoadEnv.driven) as columns, rounded to TRACE_DIGITS decimals, and ``end_state``: the
ego at the episode's last physics step. A file that cannot be read gives a record with
``skipped`` (the reader's one-line reason); a run that fails on a readable file one with
``error``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import warnings
from functools import cache
from pathlib import Path
from typing import Any

from hrl_mujoco.base.files import read_kept, write_json
from hrl_mujoco.eval.benchmark_report import TRACE_FIELDS, family

REPLAY = "replay"
PLANNER_METHOD = "pdm-planner"  # hrl_mujoco/agent/commonroad_planner.py's METHOD
LEVELS_METHOD = "pdm-planner-levels"  # agent/proposal_actions.py's METHOD
TRACE_DIGITS = 4  # decimals kept of the trace: 0.1 mm, 0.1 mrad, 0.1 mm/s


@dataclasses.dataclass(frozen=True)
class UnitSpec:
    """What one unit drives and where it keeps its result."""

    file: str  # the scenario file, as the set names it
    model: str  # the vehicle model: mujoco, single_track, kinematic
    traffic: str  # the traffic mode: replay, reactive
    fields: tuple[tuple[str, Any], ...]  # scenario fields of every unit (vehicle, --set ...)
    seed: int  # the episode's seed
    done: Path  # the unit's record (JSON)
    solution: Path  # the episode's CommonRoad solution file
    root: Path  # the benchmark's folder (paths in the record are relative to it)
    checkpoint: str | None = None  # a run trained on scenario files; None: the rule
    method: str = "commonroad-rule"
    safety_layer: bool = False  # the checkpoint's actions through agent/safety_layer.py


def run_unit(spec: UnitSpec) -> dict[str, Any]:
    """The unit's record: read from its file when it exists, is intact and was made from the
    same file content (``file_sha1``), else driven and kept. A kept record names the file as
    this run does."""
    digest = file_digest(spec.file)
    if spec.done.exists():
        kept = read_kept(spec.done, "benchmark record")
        if kept is not None and kept.get("file_sha1") == digest:
            return {**kept, "file": spec.file}
    record = {**drive(spec), "file_sha1": digest}
    write_json(spec.done, record)
    return record


def file_digest(file: str) -> str | None:
    """The SHA-1 of a file's bytes (None where it cannot be read)."""
    try:
        return hashlib.sha1(Path(file).read_bytes()).hexdigest()
    except OSError:
        return None


def _base(spec: UnitSpec) -> dict[str, Any]:
    return {"file": spec.file, "family": family(spec.file), "dynamics": spec.model,
            "traffic": spec.traffic, "method": spec.method, "seed": spec.seed}


def unit_config(spec: UnitSpec):
    """The unit's scenario config: the common fields, its model and its traffic mode. Where
    the config has no ``traffic`` field, the env replays the file's recorded obstacles, so
    'replay' is that env as it is and any other mode fails (ValueError naming the field)."""
    from hrl_mujoco.envs.config import FLAT, ScenarioConfig

    fields = dict(spec.fields)
    fields["dynamics"] = spec.model
    if "traffic" in FLAT or spec.traffic != REPLAY:
        fields["traffic"] = spec.traffic
    return ScenarioConfig.from_overrides(**fields)


def drive(spec: UnitSpec) -> dict[str, Any]:
    """The unit's episode and its record (module docstring)."""
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError
    from hrl_mujoco.studies.commonroad_study import run_episode

    out = _base(spec)
    try:
        config = unit_config(spec)
    except ValueError as exc:  # a mode this env lacks: still, a bad file is named as one
        unreadable = _unreadable(spec.file)
        return {**out, **({"skipped": unreadable} if unreadable else {"error": _line(exc)})}
    try:
        policy, config = _policy_and_config(spec, config)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # elements not modelled: the env names them
            env = CommonRoadEnv(scenario=spec.file, config=config)
    except ScenarioFileError as exc:
        return {**out, "skipped": _line(exc)}
    except Exception as exc:  # noqa: BLE001  (one unit's failure must not stop the set)
        return {**out, "error": _line(exc, named=True)}
    try:
        record = run_episode(env, spec.seed, policy)
    except Exception as exc:  # noqa: BLE001
        return {**out, "error": _line(exc, named=True)}
    record = {k: v for k, v in record.items() if not isinstance(v, list)}
    out.update(record)
    out.update(dt=env.scenario.dt, feasible=_feasibility(env),
               **_solution(env, spec), trace=trace_columns(env.driven),
               end_state=end_state(env))
    return out


def _line(exc: Exception, named: bool = False) -> str:
    """An exception's message on one line (MuJoCo's compiler errors span several), after its
    type's name where ``named``."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if named else text


def _unreadable(file: str) -> str | None:
    """The reader's reason why ``file`` cannot be used, or None."""
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, read_scenario

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read_scenario(file)
    except ScenarioFileError as exc:
        return _line(exc)
    return None


def trace_columns(driven) -> dict[str, list[float]]:
    """CommonRoadEnv.driven (DrivenState per file time step) as TRACE_FIELDS columns."""
    return {name: [int(getattr(d, name)) if name == "time_step"
                   else round(float(getattr(d, name)), TRACE_DIGITS) for d in driven]
            for name in TRACE_FIELDS}


def end_state(env) -> dict[str, float]:
    """The ego at the episode's last physics step (an ending between two of the file's time
    steps is not in the trace): the trace's fields with the time [s] instead of the step."""
    ego, phys = env.physics.ego(), env.physics
    state = {"time_s": phys.time, "x": ego.x, "y": ego.y, "yaw": ego.yaw, "speed": ego.speed,
             "lateral_speed": ego.lateral_speed, "yaw_rate": ego.yaw_rate,
             "steer": phys.steer_angle()}
    return {k: round(float(v), TRACE_DIGITS) for k, v in state.items()}


def _solution(env, spec: UnitSpec) -> dict[str, Any]:
    from hrl_mujoco.studies.commonroad_solution import vehicle_type_name, write_solution

    out: dict[str, Any] = {"vehicle_type": vehicle_type_name(env.config.vehicle.name)}
    try:
        write_solution(env, spec.solution)
    except Exception as exc:  # noqa: BLE001  (the record stands without its solution file)
        out["solution_error"] = _line(exc, named=True)
        return out
    out["solution_file"] = str(spec.solution.relative_to(spec.root))
    return out


@cache
def _checker():
    from hrl_mujoco.studies.commonroad_solution import feasibility_checker

    return feasibility_checker()[0]


def _feasibility(env) -> dict[str, bool] | None:
    from hrl_mujoco.studies.commonroad_solution import feasible

    modules = _checker()
    return None if modules is None else {m: feasible(env, m, modules) for m in ("KS", "ST")}


_runs: dict[tuple[str, str, str, bool], tuple[Any, Any]] = {}  # a worker's loaded checkpoints


def _policy_and_config(spec: UnitSpec, config):
    """The policy (None: the CommonRoad rule; the planner for PLANNER_METHOD) and the config
    it runs in: a trained run's own fields (control, gains) under the unit's
    (agent/policies.py load_policy), loaded once per worker, model and traffic mode."""
    if spec.checkpoint is None:
        if spec.method in (PLANNER_METHOD, LEVELS_METHOD):
            from hrl_mujoco.agent.commonroad_planner import PdmPlanner, planner_config
            from hrl_mujoco.agent.proposal_actions import LevelsPlanner

            planner = PdmPlanner() if spec.method == PLANNER_METHOD else LevelsPlanner()
            return planner, planner_config(config)
        return None, config
    key = (spec.checkpoint, spec.model, spec.traffic, spec.safety_layer)
    if key not in _runs:
        import torch

        from hrl_mujoco.agent.policies import load_policy

        torch.set_num_threads(1)  # a worker per core
        _, policy, run_config = load_policy(spec.checkpoint, config, scenario_files=True,
                                            safety_layer=spec.safety_layer)
        _runs[key] = (policy, run_config)
    return _runs[key]
