"""Cross-check of evaluate's CommonRoad scores with CommonRoad's own tools, in a separate venv.

commonroad-crime pins commonroad-io~=2024.3 and commonroad-drivability-checker's feasibility
module imports ``commonroad.geometry.shape`` (gone in commonroad-io 2026.1, the testbed's), so
neither runs beside the testbed. This script imports neither hrl_mujoco nor MuJoCo: it reads the
files that ``evaluate --scenario ... --solutions DIR --json METRICS`` wrote and runs in a venv
holding commonroad-crime and commonroad-drivability-checker:

    python -m venv /tmp/crime && /tmp/crime/bin/pip install commonroad-crime \
        commonroad-drivability-checker
    hrl-mujoco evaluate --scenario mjcf_scenes/commonroad --episodes 5 --solutions sols \
        --json metrics.json
    /tmp/crime/bin/python benchmarks/commonroad_crosscheck.py metrics.json --out check.json

Per episode: the driven trajectory's feasibility for the KS and ST models of its vehicle type
(commonroad_dc.feasibility.feasibility_checker.trajectory_feasibility on consecutive states),
and commonroad-crime's TTC and THW with the ego added to the scenario as a dynamic obstacle
(Solution.create_dynamic_obstacle: the vehicle type's footprint), their smallest values over
the driven time steps beside evaluate's ``min_ttc_s`` / ``min_thw_s``. Per file: the share of
episodes feasible for each model.
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any


def _load(scenario_path: str, solution_path: str):
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.common.solution import CommonRoadSolutionReader

    scenario, _ = CommonRoadFileReader(scenario_path).open()
    return scenario, CommonRoadSolutionReader.open(solution_path)


def feasibility(pps, dt: float) -> dict[str, bool]:
    """KS and ST feasibility of a planning-problem solution's ST trajectory."""
    from commonroad.common.solution import VehicleModel
    from commonroad.scenario.state import KSState
    from commonroad.scenario.trajectory import Trajectory
    from commonroad_dc.feasibility.feasibility_checker import trajectory_feasibility
    from commonroad_dc.feasibility.vehicle_dynamics import VehicleDynamics

    st = pps.trajectory
    ks = Trajectory(st.initial_time_step, [
        KSState(position=s.position, steering_angle=s.steering_angle, velocity=s.velocity,
                orientation=s.orientation, time_step=s.time_step) for s in st.state_list])
    out: dict[str, Any] = {}
    for name, traj in (("KS", ks), ("ST", st)):
        vehicle = VehicleDynamics.from_model(VehicleModel[name], pps.vehicle_type)
        ok, _ = trajectory_feasibility(traj, vehicle, dt)
        out[name] = bool(ok)
        if not ok:
            out[f"{name}_first_infeasible"] = first_infeasible(traj, vehicle, dt)
    return out


def first_infeasible(traj, vehicle, dt: float) -> dict[str, float]:
    """The first time step whose transition from the one before fails, and how far the model
    driven by the reconstructed input ends from the recorded state there (position [m],
    orientation [rad])."""
    import numpy as np
    from commonroad_dc.feasibility.feasibility_checker import state_transition_feasibility

    states = traj.state_list
    for x0, x1 in itertools.pairwise(states):
        ok, u = state_transition_feasibility(x0, x1, vehicle, dt)
        if ok:
            continue
        a0, _ = vehicle.state_to_array(x0)
        a1, _ = vehicle.state_to_array(x1)
        sim = vehicle.forward_simulation(a0, np.array([u.steering_angle_speed, u.acceleration]),
                                         dt, throw=False)
        row = {"time_step": int(x1.time_step),
               "steering_angle_speed": float(u.steering_angle_speed),
               "acceleration": float(u.acceleration)}
        if sim is not None:
            row["position_error_m"] = float(np.hypot(*(sim[:2] - a1[:2])))
            row["orientation_error_rad"] = float(
                abs((sim[4] - a1[4] + np.pi) % (2.0 * np.pi) - np.pi))
        return row
    return {}


def exact_states(scenario) -> None:
    """Interval-valued obstacle states (DEU_A9-3_1's) as exact values, as the testbed replays
    them: a position shape's centre, an interval's middle."""
    for o in scenario.dynamic_obstacles:
        for state in [o.initial_state, *o.prediction.trajectory.state_list]:
            for name in state.attributes:
                value = getattr(state, name)
                if hasattr(value, "center") and not isinstance(value, (int, float)):
                    setattr(state, name, value.center)
                elif hasattr(value, "start") and hasattr(value, "end"):
                    setattr(state, name, 0.5 * (float(value.start) + float(value.end)))


def crime_measures(scenario, solution) -> dict[str, Any]:
    """The smallest values over the ego's time steps and the vehicles present (None: none
    finite) of commonroad-crime's TTC (constant acceleration), THW (the time the ego's driven
    trajectory takes to reach the leader's present rear) and HW (distance headway; crime
    shifts both positions by half a length in x and in y, not along the heading), and, for the
    vehicles crime's HW finds ahead in the ego's lanelets, the testbed's definitions on crime's
    reference path: gap = bumper to bumper along it, THW = gap / v_ego, TTC = gap / (v_ego -
    v_other) while closing."""
    from commonroad_crime.data_structure.configuration import CriMeConfiguration
    from commonroad_crime.measure import HW, THW, TTC

    exact_states(scenario)
    ego = next(iter(solution.create_dynamic_obstacle().values()))
    scenario.add_objects(ego)
    first, last = ego.initial_state.time_step, ego.prediction.final_time_step
    scenario.assign_obstacles_to_lanelets(time_steps=list(range(first, last + 1)),
                                          obstacle_ids={ego.obstacle_id})
    config = CriMeConfiguration()
    config.update(ego_id=ego.obstacle_id, sce=scenario)
    measures = {"TTC": TTC(config), "THW": THW(config), "HW": HW(config)}
    clcs = config.vehicle.curvilinear.clcs
    best = dict.fromkeys(("TTC", "THW", "HW", "HW_THW", "HW_TTC"), math.inf)
    errors: dict[str, int] = {}
    for t in range(first, last + 1):
        v_ego = ego.state_at_time(t).velocity
        for o in scenario.dynamic_obstacles:
            if o.obstacle_id == ego.obstacle_id or o.state_at_time(t) is None:
                continue
            values = {}
            for k, m in measures.items():
                try:
                    values[k] = m.compute(o.obstacle_id, t, verbose=False)
                except Exception as exc:  # noqa: BLE001  (crime's projections raise several kinds)
                    errors[f"{k}: {type(exc).__name__}"] = errors.get(
                        f"{k}: {type(exc).__name__}", 0) + 1
                    values[k] = math.nan
            for k, v in values.items():
                if v is not None and not math.isnan(v):
                    best[k] = min(best[k], v)
            if values["HW"] is None or not math.isfinite(values["HW"]):
                continue  # not a vehicle ahead in the ego's lanelets (crime's own test)
            try:
                s_ego, _ = clcs.convert_to_curvilinear_coords(*ego.state_at_time(t).position)
                s_other, _ = clcs.convert_to_curvilinear_coords(*o.state_at_time(t).position)
            except Exception as exc:  # noqa: BLE001  (outside the path's projection domain)
                key = f"path: {type(exc).__name__}"
                errors[key] = errors.get(key, 0) + 1
                continue
            hw = (s_other - 0.5 * o.obstacle_shape.length
                  - s_ego - 0.5 * ego.obstacle_shape.length)
            if v_ego > 0.1:
                best["HW_THW"] = min(best["HW_THW"], max(hw, 0.0) / v_ego)
            closing = v_ego - o.state_at_time(t).velocity
            if closing > 1e-6:
                best["HW_TTC"] = min(best["HW_TTC"], max(hw, 0.0) / closing)
    names = {"TTC": "crime_min_ttc_s", "THW": "crime_min_thw_s", "HW": "crime_min_hw_m",
             "HW_THW": "crime_path_min_thw_s", "HW_TTC": "crime_path_min_ttc_s"}
    out: dict[str, Any] = {names[k]: (v if math.isfinite(v) else None) for k, v in best.items()}
    out["crime_errors"] = errors  # measure: exception -> (vehicle, time step) pairs it raised on
    return out


def _f(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def _check(r: dict[str, Any], files: dict[str, str], no_crime: bool) -> dict[str, Any]:
    """One episode's record of evaluate: its solution file's feasibility and crime's measures."""
    t0 = time.perf_counter()
    scenario, solution = _load(files[r["scenario_id"]], r["solution_file"])
    (pps,) = solution.planning_problem_solutions
    row = {"scenario_id": r["scenario_id"], "solution_file": r["solution_file"],
           "termination": r["termination"], "states": len(pps.trajectory.state_list),
           "feasible": feasibility(pps, scenario.dt),
           **steering_rate(pps.trajectory.state_list, scenario.dt),
           "min_ttc_s": r["min_ttc_s"], "min_thw_s": r["min_thw_s"]}
    if not no_crime:
        row.update(crime_measures(scenario, solution))
    row["seconds"] = time.perf_counter() - t0
    return row


def steering_rate(states, dt: float) -> dict[str, Any]:
    """The driven trajectory's largest steering-angle rate between consecutive states [rad/s]
    and the time step it ends at (the checker's inputs are bounded by the vehicle type's)."""
    rates = [((b.steering_angle - a.steering_angle) / dt, int(b.time_step))
             for a, b in itertools.pairwise(states)]
    if not rates:
        return {"max_steering_rate_rad_s": None, "max_steering_rate_step": None}
    rate, step = max(rates, key=lambda r: abs(r[0]))
    return {"max_steering_rate_rad_s": float(rate), "max_steering_rate_step": step}


def _provenance(argv: list[str], made_by: dict[str, Any], seconds: float) -> dict[str, Any]:
    """What made the file: the command, the venv's CommonRoad libraries, the machine, the
    evaluate commands that wrote the solutions, wall time."""
    import platform
    from importlib import metadata

    libraries = {}
    for name in ("commonroad-io", "commonroad-crime", "commonroad-drivability-checker",
                 "commonroad-vehicle-models", "numpy"):
        try:
            libraries[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            libraries[name] = None
    libraries["python"] = platform.python_version()
    return {"command": " ".join(["python", "benchmarks/commonroad_crosscheck.py", *argv]),
            "libraries": libraries, "machine": platform.platform(), "evaluate": made_by,
            "wall_seconds": round(seconds, 3)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("metrics", nargs="+", help="evaluate's JSON files (with --solutions)")
    p.add_argument("--out", help="the results as JSON")
    p.add_argument("--no-crime", action="store_true", help="feasibility only")
    a = p.parse_args(argv)
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")
    start = time.perf_counter()
    rows, shares, made_by = [], {}, {}
    for path in a.metrics:
        metrics = json.loads(Path(path).read_text())
        made_by[path] = metrics.get("provenance", {}).get("command")
        files = {Path(f).stem: f for f in metrics["scenario_files"]}
        for r in metrics["per_episode"]:
            if "solution_file" not in r:
                print(f"{path}: episode records without solution_file (run evaluate with "
                      "--solutions)", file=sys.stderr)
                return 2
            rows.append(_check(r, files, a.no_crime))
    for row in rows:
        s = shares.setdefault(row["scenario_id"], {"episodes": 0, "KS": 0, "ST": 0})
        s["episodes"] += 1
        for m in ("KS", "ST"):
            s[m] += int(row["feasible"][m])
        print(f"{row['scenario_id']:24s} {Path(row['solution_file']).name:40s} states "
              f"{row['states']:3d} KS {row['feasible']['KS']!s:5s} ST "
              f"{row['feasible']['ST']!s:5s} TTC ours {_f(row['min_ttc_s'])} crime "
              f"{_f(row.get('crime_min_ttc_s'))} on crime's path "
              f"{_f(row.get('crime_path_min_ttc_s'))} | THW ours {_f(row['min_thw_s'])} crime "
              f"{_f(row.get('crime_min_thw_s'))} on crime's path "
              f"{_f(row.get('crime_path_min_thw_s'))} | HW {_f(row.get('crime_min_hw_m'))}")
    per_file = {k: {"episodes": v["episodes"], "feasible_share_KS": v["KS"] / v["episodes"],
                    "feasible_share_ST": v["ST"] / v["episodes"]} for k, v in shares.items()}
    for k, v in per_file.items():
        print(f"{k}: {v['episodes']} episodes, feasible KS {v['feasible_share_KS']:.2f}, "
              f"ST {v['feasible_share_ST']:.2f}")
    if a.out:
        argv_list = sys.argv[1:] if argv is None else argv
        record = {"per_file": per_file, "per_episode": rows,
                  "provenance": _provenance(argv_list, made_by, time.perf_counter() - start)}
        Path(a.out).write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
