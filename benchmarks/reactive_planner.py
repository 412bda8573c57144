"""CommonRoad's own sampling planner (commonroad-reactive-planner) driven on a folder of
scenario files, one episode per file, with the replayed traffic of the file.

The planner pins commonroad-io 2024.3, so it runs out of process, in a venv of its own; this
script imports nothing of the testbed:

    python -m venv /work/venvs/crp
    /work/venvs/crp/bin/pip install commonroad-reactive-planner==2025.1
    /work/venvs/crp/bin/python benchmarks/reactive_planner.py /work/sets/real --out DIR

The episode follows the package's own replanning loop (its run_planner.py): the planner's
default configuration (ReactivePlannerConfiguration() with the vehicle of its default type,
the BMW 320i), the shortest reference path of commonroad-route-planner and the coordinate
system on it by the package's own helpers (utility.utils_coordinate_system; the 2024.1
run_planner.py's calls fail on 2025.1), a new plan every ``replanning_frequency`` (3) steps,
the planned states followed in between (the planner's own kinematic model: its states are
where the ego is). Two settings differ from the
defaults and change no plan: ``debug.multiproc`` off (the kinematic check forked six processes
per plan on a machine of two cores, and the order in which they answer is not fixed) and the
log level ERROR (the planner logs every plan at INFO).

Per step the driven state is checked, as CommonRoad would judge a solution:
- the goal: GoalRegion.is_reached on the state with its position at the car's centre (the
  planner's states are at the rear axle; the package's goal_reached shifts them the same way);
- collisions: the car's box at the centre against every obstacle's occupancy at that time step
  with the drivability checker's collision checker (obstacles only, no road boundary);
- the end of the episode: the goal's latest time step, else the file's horizon (HORIZON_RULE).
An episode ends at the goal, at the first collision, where the planner returns no trajectory
("no feasible trajectory", as run_planner.py stops), at a crash (an exception: its one-line
reason and the frame it came from), or at the last time step (timeout).

``--fix`` applies the generic fixes (GENERIC_FIXES) that let the planner run on files it
crashes on as installed; without it the planner runs as installed. Each file runs in a child
process with a CPU-time limit (``--timeout``, CPU seconds: a limit that does not follow the
machine's load; a wall-time limit of WALL_PER_CPU times it ends a child that waits). Output in DIR: ``records/<file>.json`` per file
(kept: a later run skips the files done) and ``records.jsonl``, all of them in file order.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

# The episode's last time step where the goal has no time interval: the obstacles' last
# recorded time step, else DEFAULT_HORIZON_S after the start (the testbed's reader's rule,
# hrl_mujoco/envs/commonroad/reader.py's horizon(), so both drive the same length of episode).
DEFAULT_HORIZON_S = 20.0
HORIZON_RULE = "the goal's latest time step, else the obstacles' last, else 20 s"
# A child's wall-time limit, in multiples of its CPU-time limit: the CPU limit is the one that
# holds on a loaded machine; the wall limit only ends a child that waits on something.
WALL_PER_CPU = 10
# The generic fixes of --fix, each applied to every file alike.
GENERIC_FIXES = {
    "projection_domain": "a point outside the reference path's projection domain is "
                         "infeasible: the planner's kinematic check takes None from "
                         "convert_to_cartesian_coords there (its out-of-domain branch), while "
                         "commonroad-clcs 2025 raises CurvilinearProjectionDomain*Error",
    "standstill_log": "the standstill trajectory returned where plan() computed it and then "
                      "raised on its own log line (an f-string formats relative_costs, None "
                      "when no sample was kinematically feasible, with .3f)",
}
# The error each fix stands in for: the installed planner's crash where the fix first engages.
FIX_STANDS_FOR = {
    "projection_domain": "CurvilinearProjectionDomainLongitudinalError: Longitudinal coordinate "
                         "outside of curvilinear projection domain",
    "standstill_log": "TypeError: unsupported format string passed to NoneType.__format__",
}


def fail(message: str) -> None:
    """A user's mistake: one line on stderr, exit status 2."""
    print(message, file=sys.stderr)
    raise SystemExit(2)


def last_time_step(scenario, problem) -> int:
    """The episode's last time step (HORIZON_RULE)."""
    t0 = int(problem.initial_state.time_step)
    ends = [getattr(s, "time_step", None) for s in problem.goal.state_list]
    if all(e is not None for e in ends):
        return max(int(getattr(e, "end", e)) for e in ends)
    recorded = [int(o.prediction.trajectory.final_state.time_step)
                for o in scenario.dynamic_obstacles
                if getattr(o.prediction, "trajectory", None) is not None]
    last = max(recorded, default=t0)
    return last if last > t0 else t0 + max(1, round(DEFAULT_HORIZON_S / float(scenario.dt)))


def where(exc: BaseException) -> str:
    """The innermost frame of an exception's traceback: file name, line, function."""
    frame = traceback.extract_tb(exc.__traceback__)[-1]
    return f"{Path(frame.filename).name}:{frame.lineno} {frame.name}"


def one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".strip()


class Judge:
    """Goal and collision checks of driven states (centre positions)."""

    def __init__(self, scenario, problem, length: float, width: float):
        from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
            create_collision_checker,
        )

        self.scenario, self.goal = scenario, problem.goal
        self.length, self.width = length, width
        self.checker = create_collision_checker(scenario)

    def box(self, x: float, y: float, yaw: float):
        from commonroad_dc import pycrcc

        return pycrcc.RectOBB(self.length / 2.0, self.width / 2.0, yaw, x, y)

    def goal_reached(self, step: int, x: float, y: float, yaw: float, speed: float) -> bool:
        import numpy as np
        from commonroad.scenario.state import CustomState

        state = CustomState(time_step=step, position=np.array([x, y]), orientation=yaw,
                            velocity=speed)
        return bool(self.goal.is_reached(state))

    def collision(self, step: int, x: float, y: float, yaw: float) -> dict | None:
        """The first obstacle the box meets at ``step`` with its state then, or None."""
        from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
            create_collision_object,
        )

        box = self.box(x, y, yaw)
        if not self.checker.time_slice(step).collide(box):
            return None
        for o in self.scenario.obstacles:
            occupancy = o.occupancy_at_time(step)
            if occupancy is None or not create_collision_object(occupancy.shape).collide(box):
                continue
            static = o.obstacle_role.value == "static"
            state = o.initial_state if static else o.state_at_time(step)
            return {"time_step": step, "obstacle_id": int(o.obstacle_id),
                    "obstacle_type": o.obstacle_type.value, "static": static,
                    "x": float(state.position[0]), "y": float(state.position[1]),
                    "yaw": float(getattr(state, "orientation", 0.0) or 0.0),
                    "speed": float(getattr(state, "velocity", 0.0) or 0.0),
                    "length": float(getattr(o.obstacle_shape, "length", 0.0)),
                    "width": float(getattr(o.obstacle_shape, "width", 0.0))}
        return {"time_step": step, "obstacle_id": None}


def guard_projection_domain(coordinate_system, record: dict) -> None:
    """The projection_domain fix: the coordinate system's convert_to_cartesian_coords gives
    None where commonroad-clcs raises a projection-domain error; each such catch is counted in
    ``record["fix_engaged"]`` with the planning step of the first (``fix_first_step``), so the
    installed planner's crash is known too: it raises there, the history before is the same."""
    from commonroad_clcs.pycrccosy import (
        CurvilinearProjectionDomainLateralError,
        CurvilinearProjectionDomainLongitudinalError,
    )

    convert = coordinate_system.convert_to_cartesian_coords
    outside = (CurvilinearProjectionDomainLongitudinalError,
               CurvilinearProjectionDomainLateralError)

    def guarded(s: float, d: float):
        try:
            return convert(s, d)
        except outside:
            record["fix_engaged"] += 1
            if record["fix_first_step"] is None:
                record["fix_first_step"] = record["planning_step"]
            return None

    coordinate_system.convert_to_cartesian_coords = guarded


def plan_with_standstill_fix(planner, record: dict):
    """planner.plan() under the standstill_log fix: where it raises on the log line after
    computing the standstill trajectory (the car at rest, no sample kinematically feasible),
    that trajectory in plan()'s output form; counted in ``standstill_fix_engaged`` with the
    planning step of the first (``standstill_fix_first_step``)."""
    try:
        return planner.plan()
    except TypeError as exc:
        if "NoneType.__format__" not in str(exc) or planner.x_0.velocity > 0.05:
            raise
        record["standstill_fix_engaged"] += 1
        if record["standstill_fix_first_step"] is None:
            record["standstill_fix_first_step"] = record["planning_step"]
        return planner._create_output(planner._compute_standstill_trajectory())


def episode(path: Path, fix: bool) -> dict:
    """One planner episode on the file: its record (see the module's docstring)."""
    import logging

    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad_rp.reactive_planner import ReactivePlanner
    from commonroad_rp.state import ReactivePlannerState
    from commonroad_rp.utility.config import ReactivePlannerConfiguration
    from commonroad_rp.utility.utils_coordinate_system import (
        create_coordinate_system,
        create_initial_ref_path,
    )

    logging.getLogger("RP_LOGGER").setLevel(logging.ERROR)
    record: dict = {"file": path.name, "fixes": sorted(GENERIC_FIXES) if fix else [],
                    "states": [], "ending": None, "goal_reached": False, "collision": None,
                    "no_feasible_trajectory": None, "crash": None, "plans": 0,
                    "planning_s": 0.0, "fix_engaged": 0, "fix_first_step": None,
                    "standstill_fix_engaged": 0, "standstill_fix_first_step": None,
                    "planning_step": None}
    stage = "read"
    step = None
    try:
        scenario, problems = CommonRoadFileReader(str(path)).open()
        problem = next(iter(problems.planning_problem_dict.values()))
        record.update(scenario_id=str(scenario.scenario_id), dt=float(scenario.dt),
                      planning_problem_id=int(problem.planning_problem_id),
                      initial_time_step=int(problem.initial_state.time_step))
        last = last_time_step(scenario, problem)
        record["last_time_step"] = last

        stage = "configure"
        config = ReactivePlannerConfiguration()
        config.vehicle.update_vehicle_config({})  # the default vehicle type's parameters
        config.debug.multiproc = False
        config.debug.logging_level = "ERROR"
        config.update(scenario=scenario, planning_problem=problem)
        config.planning_problem_set = problems
        vehicle = config.vehicle
        record["vehicle"] = {"length": vehicle.length, "width": vehicle.width,
                             "wb_rear_axle": vehicle.wb_rear_axle,
                             "wheelbase": vehicle.wheelbase}
        judge = Judge(scenario, problem, vehicle.length, vehicle.width)

        stage = "route"
        reference = create_initial_ref_path(scenario.lanelet_network, problem)

        stage = "planner"
        planner = ReactivePlanner(config)
        coordinate_system = create_coordinate_system(reference)
        if fix:
            guard_projection_domain(coordinate_system, record)
        planner.set_reference_path(coordinate_system=coordinate_system)
        planner.record_state_and_input(planner.x_0)

        def drive(state) -> str | None:
            """Record a driven state (rear axle) and judge it; the ending or None."""
            centre = ReactivePlannerState.shift_state_to_center(state, vehicle.wb_rear_axle)
            k = int(state.time_step)
            x, y = float(centre.position[0]), float(centre.position[1])
            yaw, v = float(centre.orientation), float(centre.velocity)
            record["states"].append([k, round(x, 3), round(y, 3), round(yaw, 4), round(v, 3)])
            hit = judge.collision(k, x, y, yaw)
            if hit is not None:
                record["collision"] = hit
                return "collision"
            if judge.goal_reached(k, x, y, yaw, v):
                record["goal_reached"] = True
                return "goal"
            return "timeout" if k >= last else None

        stage = "loop"
        ending = drive(planner.x_0)
        optimal = None
        while ending is None:
            count = len(planner.record_state_list) - 1
            step = record["planning_step"] = int(planner.x_0.time_step)
            offset = count % config.planning.replanning_frequency
            if offset == 0:
                planner.set_desired_velocity(current_speed=planner.x_0.velocity)
                t_plan = time.perf_counter()
                optimal = plan_with_standstill_fix(planner, record) if fix else planner.plan()
                record["plans"] += 1
                record["planning_s"] += time.perf_counter() - t_plan
                if not optimal:
                    x0 = ReactivePlannerState.shift_state_to_center(planner.x_0,
                                                                    vehicle.wb_rear_axle)
                    # The planner's counts of its last sampling level: why no sample held.
                    record["no_feasible_trajectory"] = {
                        "time_step": step, "x": float(x0.position[0]),
                        "y": float(x0.position[1]), "speed": float(x0.velocity),
                        "samples": int(planner.total_count_samples),
                        "kinematically_infeasible": int(planner.infeasible_count_kinematics),
                        "colliding": int(planner.infeasible_count_collision),
                        "by_constraint": dict(planner.infeasible_reason_dict)}
                    ending = "no_feasible_trajectory"
                    break
            # plan() gives (Cartesian trajectory, longitudinal states, lateral states)
            state = optimal[0].state_list[1 + offset]
            planner.record_state_and_input(state)
            planner.reset(initial_state_cart=planner.record_state_list[-1],
                          initial_state_curv=(optimal[1][1 + offset], optimal[2][1 + offset]),
                          collision_checker=planner.collision_checker,
                          coordinate_system=planner.coordinate_system)
            ending = drive(state)
        record["ending"] = ending
    except Exception as exc:  # noqa: BLE001  (the planner raises many kinds; each is a finding)
        record["ending"] = "crash"
        record["crash"] = {"stage": stage, "time_step": step, "reason": one_line(exc),
                           "where": where(exc)}
    record["planning_s"] = round(record["planning_s"], 3)
    return record


def limit_cpu(seconds: float) -> None:
    """The kernel stops this process after ``seconds`` of CPU time (SIGXCPU): set in the
    child itself, as a preexec_fn is unsafe beside the parent's threads."""
    import resource

    limit = math.ceil(seconds)
    resource.setrlimit(resource.RLIMIT_CPU, (limit, limit + 1))


def run_file(path: Path, out: Path, fix: bool, cpu_limit: float) -> dict:
    """The file's episode in a child process under the CPU-time limit (and a wall-time limit
    of WALL_PER_CPU times it, for a child that waits); its record, kept in ``out``."""
    args = [sys.executable, __file__, "--one", str(path), "--record", str(out),
            "--timeout", str(cpu_limit)]
    if fix:
        args.append("--fix")
    start = time.perf_counter()
    reason = None
    try:
        done = subprocess.run(args, capture_output=True, text=True, check=False,
                              timeout=WALL_PER_CPU * cpu_limit)
        if not out.exists():
            lines = (done.stderr or "").strip().splitlines()
            reason = (f"no result within the {cpu_limit:g} s CPU-time limit"
                      if done.returncode == -signal.SIGXCPU else
                      f"exit {done.returncode}: {lines[-1] if lines else ''}")
    except subprocess.TimeoutExpired:
        reason = f"no result within the {WALL_PER_CPU * cpu_limit:g} s wall-time limit"
    if reason is not None:
        record = {"file": path.name, "ending": "crash", "states": [],
                  "fixes": sorted(GENERIC_FIXES) if fix else [],
                  "crash": {"stage": "limit", "time_step": None, "reason": reason,
                            "where": None}}
        out.write_text(json.dumps(record) + "\n")
    record = json.loads(out.read_text())
    record["wall_s"] = round(time.perf_counter() - start, 2)
    return record


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folder", nargs="?", help="a folder of .xml scenario files (or one file)")
    p.add_argument("--out", help="output folder (records/ and records.jsonl)")
    p.add_argument("--fix", action="store_true", help="apply GENERIC_FIXES")
    p.add_argument("--timeout", type=float, default=120.0,
                   help="CPU seconds per file (the wall limit is WALL_PER_CPU times it)")
    p.add_argument("--workers", type=int, default=1, help="files run at once")
    p.add_argument("--limit", type=int, default=None, help="only the first N files")
    p.add_argument("--spread", type=int, default=1, metavar="K",
                   help="run every K-th file first, then the next of every K, ...: any part "
                        "of the run that is done is spread over the folder (the default 1: "
                        "in name order)")
    p.add_argument("--collect", action="store_true",
                   help="only write records.jsonl from the records kept in --out")
    p.add_argument("--one", help=argparse.SUPPRESS)  # child: one file
    p.add_argument("--record", help=argparse.SUPPRESS)  # child: where its record goes
    a = p.parse_args(argv)
    if a.one:
        limit_cpu(a.timeout)
        record = episode(Path(a.one), a.fix)
        Path(a.record).write_text(json.dumps(record) + "\n")
        return
    if not a.folder or not a.out:
        fail("reactive_planner.py: give a scenario folder (or file) and --out DIR")
    src = Path(a.folder)
    if src.is_dir():
        files = sorted(f for f in src.iterdir() if f.name.endswith(".xml"))
    elif src.is_file() and src.name.endswith(".xml"):
        files = [src]
    else:
        fail(f"reactive_planner.py: {src} is neither a folder nor an .xml file")
    if not files:
        fail(f"reactive_planner.py: {src} holds no .xml files")
    if a.timeout <= 0 or a.workers < 1 or a.spread < 1:
        fail("reactive_planner.py: --timeout must be positive, --workers and --spread at "
             "least 1")
    files = files[:a.limit] if a.limit else files
    out = Path(a.out)
    (out / "records").mkdir(parents=True, exist_ok=True)
    if a.collect:
        kept = [out / "records" / f"{f.name.removesuffix('.xml')}.json" for f in files]
        write_records(out, [json.loads(k.read_text()) for k in kept if k.exists()])
        return
    order = [f for start in range(a.spread) for f in files[start::a.spread]]

    def one(path: Path) -> dict:
        target = out / "records" / f"{path.name.removesuffix('.xml')}.json"
        if target.exists():
            return json.loads(target.read_text())
        record = run_file(path, target, a.fix, a.timeout)
        target.write_text(json.dumps(record) + "\n")
        crash = record.get("crash") or {}
        print(f"{path.name}: {record['ending']} {crash.get('reason', '')}".rstrip(), flush=True)
        return record

    with ThreadPoolExecutor(a.workers) as pool:
        done = dict(zip(order, pool.map(one, order)))
    write_records(out, [done[f] for f in files])


def write_records(out: Path, records: list[dict]) -> None:
    """records.jsonl (in file order) and the count of each ending on stdout."""
    with open(out / "records.jsonl", "w") as f:
        f.writelines(json.dumps(r) + "\n" for r in records)
    endings: dict[str, int] = {}
    for r in records:
        endings[r["ending"]] = endings.get(r["ending"], 0) + 1
    print(json.dumps({"files": len(records), "endings": endings}))


if __name__ == "__main__":
    main()
