"""The ego's driven trajectory as a CommonRoad solution file (commonroad-io's solution classes
and writer), and its feasibility for CommonRoad's KS and ST models where
commonroad-drivability-checker imports.

The trajectory holds the ego's state at each of the file's time steps from the planning
problem's initial one to the last before the episode ended (CommonRoadEnv.driven). It is
written as ST states: position (the centre of gravity), steering angle (the front wheels'
mean angle), velocity (the centre of mass's speed), orientation, yaw rate and slip angle (the
centre of mass's velocity against the heading). KS states are the same without yaw rate and
slip angle.

The vehicle type is the preset's CommonRoad parameter set (bmw_320i, ford_escort,
vw_vanagon); the testbed's default car is not one of CommonRoad's and is written as the BMW
320i, the set hrl_mujoco/sim/reference_models.py builds its reduced models from.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.base.files import write_atomic

VEHICLE_TYPES = {"bmw_320i": "BMW_320i", "ford_escort": "FORD_ESCORT",
                 "vw_vanagon": "VW_VANAGON", "default": "BMW_320i"}
COST_FUNCTION = "SA1"


def vehicle_type_name(vehicle: str) -> str:
    """The CommonRoad vehicle type written for the preset ``vehicle`` (BMW_320i for a vehicle
    file or the default car)."""
    return VEHICLE_TYPES.get(vehicle, "BMW_320i")


def trajectory(driven, model: str = "ST"):
    """A commonroad-io Trajectory of KS or ST states from CommonRoadEnv.driven."""
    from commonroad.scenario.state import KSState, STState
    from commonroad.scenario.trajectory import Trajectory

    states = []
    for d in driven:
        fields = {"time_step": int(d.time_step), "position": np.array([d.x, d.y]),
                  "steering_angle": d.steer, "velocity": math.hypot(d.speed, d.lateral_speed),
                  "orientation": d.yaw}
        if model == "ST":
            states.append(STState(**fields, yaw_rate=d.yaw_rate,
                                  slip_angle=math.atan2(d.lateral_speed, max(d.speed, 1e-9))))
        elif model == "KS":
            states.append(KSState(**fields))
        else:
            raise ValueError(f"vehicle model {model!r} is not one of KS, ST")
    return Trajectory(int(driven[0].time_step), states)


def solution(env, model: str = "ST"):
    """The commonroad-io Solution of the episode just driven by ``env`` (a CommonRoadEnv)."""
    from commonroad.common.solution import (
        CostFunction,
        PlanningProblemSolution,
        Solution,
        VehicleModel,
        VehicleType,
    )

    sc = env.scenario
    pps = PlanningProblemSolution(
        planning_problem_id=int(sc.planning_problem_id),
        vehicle_model=VehicleModel[model],
        vehicle_type=VehicleType[vehicle_type_name(env.config.vehicle.name)],
        cost_function=CostFunction[COST_FUNCTION],
        trajectory=trajectory(env.driven, model))
    return Solution(sc.benchmark_id, [pps], date=None)


def write_solution(env, path: str | Path, model: str = "ST") -> Path:
    """The episode's solution file at ``path`` (commonroad-io's CommonRoadSolutionWriter)."""
    from commonroad.common.solution import CommonRoadSolutionWriter

    text = CommonRoadSolutionWriter(solution(env, model)).dump(pretty=True)
    path = Path(path)
    write_atomic(path, lambda tmp: Path(tmp).write_text(text))
    return path


def feasibility_checker():
    """commonroad_dc.feasibility's modules, or the one-line reason they do not import."""
    try:
        from commonroad_dc.feasibility import feasibility_checker as checker
        from commonroad_dc.feasibility import vehicle_dynamics
    except Exception as exc:  # noqa: BLE001  (a missing package or one built for another commonroad-io)
        return None, f"commonroad_dc.feasibility does not import ({type(exc).__name__}: {exc})"
    return (checker, vehicle_dynamics), None


def feasible(env, model: str, modules) -> bool:
    """Whether the episode's driven trajectory is feasible for CommonRoad's ``model`` (KS or
    ST) of the written vehicle type: commonroad_dc's trajectory_feasibility, which searches
    inputs within the model's bounds reaching each next state."""
    from commonroad.common.solution import VehicleModel, VehicleType

    checker, dynamics = modules
    vehicle = dynamics.VehicleDynamics.from_model(
        VehicleModel[model], VehicleType[vehicle_type_name(env.config.vehicle.name)])
    ok, _ = checker.trajectory_feasibility(trajectory(env.driven, model), vehicle,
                                           env.scenario.dt)
    return bool(ok)


def feasibility_summary(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per scenario file: the episodes and the share of them feasible for KS and for ST."""
    out: dict[str, Any] = {}
    for r in records:
        f = r.get("feasible")
        if not f:
            continue
        row = out.setdefault(r["scenario_id"], {"episodes": 0, "KS": 0, "ST": 0})
        row["episodes"] += 1
        for m in ("KS", "ST"):
            row[m] += int(bool(f[m]))
    return {k: {"episodes": v["episodes"], "feasible_share_KS": v["KS"] / v["episodes"],
                "feasible_share_ST": v["ST"] / v["episodes"]} for k, v in out.items()}


def score_episode(env, index: int, seed: int, solutions: str | Path | None,
                  modules) -> dict[str, Any]:
    """The episode's solution file (in the folder ``solutions``, when given) and its KS / ST
    feasibility (None without commonroad_dc)."""
    out: dict[str, Any] = {"vehicle_type": vehicle_type_name(env.config.vehicle.name)}
    if solutions is not None:
        name = f"{index:03d}_{env.scenario.scenario_id}_seed{seed}.xml"
        out["solution_file"] = str(write_solution(env, Path(solutions) / name))
    out["feasible"] = None if modules is None else {m: feasible(env, m, modules)
                                                    for m in ("KS", "ST")}
    return out
