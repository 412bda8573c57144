"""commonroad-reactive-planner's episodes (benchmarks/reactive_planner.py's records) scored
with the testbed's closed-loop score, beside the testbed rule's records of the same files.

    .venv/bin/python benchmarks/reactive_planner_compare.py FIXED/records.jsonl \\
        --scenarios /work/sets/real [--ours BENCH/records.jsonl] --out DIR

Runs in the testbed's env (it reads each file with hrl_mujoco.envs.commonroad.reader). The
planner's records are those of a ``--fix`` run; the planner as installed is derived from them:
a fix changes nothing before it first engages, and the installed planner raises there (the
error the fix stands in for, at the record's ``fix_first_step`` or
``standstill_fix_first_step``), so an installed episode is the fixed one cut at that step,
ending in a crash. ``--installed RECORDS.jsonl`` (a run without ``--fix``) checks that derivation on the
files it holds.

Every figure of every column comes from the same functions on the driven states at the file's
time steps (the planner's from its record, the rule's from its ``trace``), so the columns are
scored alike:
- lane heading: the lanelet under the car's centre whose centre line runs nearest its yaw,
  the line's heading at its projection (NaN on no lanelet);
- drivable area: every footprint corner inside the reader's road (the union of the lanelet
  polygons closed by 0.5 m), the env's off_road rule, at every sample;
- collision: the car's footprint and the obstacle's at the ending step (the planner's record
  names the obstacle; for the rule, the obstacle whose footprint meets or lies nearest the
  car's), whether the car's footprint lay within one lanelet then;
- time to collision: to the leader in the car's lane (the nearest vehicle ahead, its centre
  within half the lanelet's width of the lane's centre line), gap bumper to bumper along the
  lane over the closing speed along it, least over the samples (the env's rule, neighbours.py);
- progress: along the start lanelet's route polyline (LaneNetwork.lane_polyline) from the
  start's projection to the goal centre's (the straight distance where the goal does not lie
  ahead on it, within GOAL_OFF_LANE_M); how far along it the last sample got;
- no speed limits (the reader gives none), so speed_limit_compliance is 1 throughout.
A crash scores 0 (no trajectory came back); every other ending is scored on its states.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.reader import (
    CommonRoadScenario,
    ScenarioFileError,
    heading_error,
    read_scenario,
)
from hrl_mujoco.eval.planner_score import (
    CollisionGeometry,
    EgoTrace,
    RouteProgress,
    episode_score,
    ttc_score,
)

TESTBED_CAR = (4.5, 1.8)  # m, the default car's footprint (length, width) the rule drives
GOAL_OFF_LANE_M = 10.0  # m: a goal centre farther off the start's route line is not on it
ROUTE_AHEAD_M = 5000.0  # m of route polyline past the start lanelet's start
ENDINGS = ("goal", "collision", "off_road", "loss_of_control", "timeout",
           "no_feasible_trajectory", "crash")
# The error the installed planner raises where each fix of reactive_planner.py first engages.
FIX_ERRORS = {"projection_domain": "CurvilinearProjectionDomainLongitudinalError",
              "standstill_log": "TypeError: unsupported format string passed to "
                                "NoneType.__format__"}


def fail(message: str) -> None:
    """A user's mistake: one line on stderr, exit status 2."""
    print(message, file=sys.stderr)
    raise SystemExit(2)


def read_jsonl(path: Path, what: str) -> list[dict]:
    if not path.is_file():
        fail(f"{what} {path}: no such file")
    try:
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    except json.JSONDecodeError as exc:
        fail(f"{what} {path}: not JSON lines ({exc})")
    return []


class Road:
    """A scenario's lanelets as polygons and lines for the per-sample look-ups."""

    def __init__(self, sc: CommonRoadScenario):
        self.sc = sc
        self.polygons, self.lines, self.half_width = {}, {}, {}
        for k, ll in sc.network.lanelets.items():
            poly = shapely.Polygon(np.concatenate([ll.left, ll.right[::-1]])).buffer(0.01)
            shapely.prepare(poly)
            self.polygons[k] = poly
            self.lines[k] = Polyline(ll.center)
            n = min(len(ll.left), len(ll.right))
            self.half_width[k] = 0.5 * float(np.mean(np.linalg.norm(ll.left[:n] - ll.right[:n],
                                                                    axis=1)))

    def lanelet(self, x: float, y: float, yaw: float) -> int | None:
        """The lanelet under (x, y) whose centre line runs nearest ``yaw``, or None."""
        best, best_err = None, math.inf
        point = shapely.Point(x, y)
        for k, poly in self.polygons.items():
            if poly.contains(point):
                s, _ = self.lines[k].project(x, y)
                err = abs(heading_error(yaw, self.lines[k].heading(s)))
                if err < best_err:
                    best, best_err = k, err
        return best

    def heading(self, k: int | None, x: float, y: float) -> float:
        if k is None:
            return math.nan
        s, _ = self.lines[k].project(x, y)
        return self.lines[k].heading(s)

    def in_one_lanelet(self, corners: np.ndarray) -> bool:
        return any(shapely.contains_xy(p, corners[:, 0], corners[:, 1]).all()
                   for p in self.polygons.values())

    def on_road(self, corners: np.ndarray) -> bool:
        return bool(shapely.contains_xy(self.sc.road, corners[:, 0], corners[:, 1]).all())


def corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2.0, width / 2.0]
    return np.array([x, y]) + local @ np.array([[c, s], [-s, c]])


def obstacle_at(o, t: float) -> tuple[float, float, float, float] | None:
    """An obstacle's (x, y, yaw, speed) at ``t`` s after the start (its recorded state at that
    time), None where it is not present then."""
    if o.static:
        return float(o.x[0]), float(o.y[0]), float(o.yaw[0]), 0.0
    i = int(np.argmin(np.abs(o.times - t))) if len(o.times) else -1
    if i < 0 or abs(float(o.times[i]) - t) > 1e-4:
        return None
    return float(o.x[i]), float(o.y[i]), float(o.yaw[i]), float(o.speed[i])


def collision_geometry(road: Road, trace: dict, length: float, width: float,
                       obstacle_id: int | None) -> CollisionGeometry | None:
    """Both vehicles at the trace's last sample: the named obstacle, else the one whose
    footprint meets (or lies nearest) the car's."""
    t, x, y = trace["t"][-1], trace["x"][-1], trace["y"][-1]
    yaw, v = trace["yaw"][-1], trace["speed"][-1]
    ego = shapely.Polygon(corners(x, y, yaw, length, width))
    best, best_d = None, math.inf
    for o in road.sc.obstacles:
        state = obstacle_at(o, t)
        if state is None or (obstacle_id is not None and o.id != obstacle_id):
            continue
        d = ego.distance(shapely.Polygon(corners(state[0], state[1], state[2], o.length,
                                                 o.width)))
        if d < best_d:
            best, best_d = (o, state), d
    if best is None:
        return None
    o, (ox, oy, oyaw, ov) = best
    return CollisionGeometry(x, y, yaw, v, length, width, ox, oy, oyaw, ov, o.length, o.width,
                             o.static, road.in_one_lanelet(corners(x, y, yaw, length, width)))


def min_ttc(road: Road, trace: dict, lanelets: list, length: float) -> float | None:
    """The least time to collision to the leader in the car's lane over the samples."""
    best = math.inf
    network = road.sc.network
    for t, x, y, yaw, v, k in zip(trace["t"], trace["x"], trace["y"], trace["yaw"],
                                  trace["speed"], lanelets):
        if k is None:
            continue
        lane = network.lane_polyline(k)
        s_e, _ = lane.project(x, y)
        v_e = v * math.cos(yaw - lane.heading(s_e))
        lead = None
        for o in road.sc.obstacles:
            state = obstacle_at(o, t)
            if state is None:
                continue
            s_o, d_o = lane.project(state[0], state[1])
            if s_o <= s_e or abs(d_o) > road.half_width[k]:
                continue
            gap = s_o - s_e - 0.5 * (length + o.length)
            if lead is None or gap < lead[0]:
                lead = (gap, state[3] * math.cos(state[2] - lane.heading(s_o)))
        if lead is not None and lead[1] - v_e < -1e-6:
            best = min(best, max(lead[0], 0.0) / (v_e - lead[1]))
    return best if math.isfinite(best) else None


def route_progress(road: Road, trace: dict, lanelets: list) -> RouteProgress:
    """The route's length from the start to the goal centre and how far along it the car got."""
    goal = road.sc.goal_centre
    if goal is None:
        return RouteProgress(None, 0.0)
    x0, y0, x1, y1 = trace["x"][0], trace["y"][0], trace["x"][-1], trace["y"][-1]
    k0 = lanelets[0]
    if k0 is not None:
        line = road.sc.network.lane_polyline(k0, ahead=ROUTE_AHEAD_M, behind=0.0)
        s0, _ = line.project(x0, y0)
        sg, dg = line.project(*goal)
        if sg > s0 and abs(dg) <= GOAL_OFF_LANE_M:
            s1, _ = line.project(x1, y1)
            return RouteProgress(sg - s0, float(np.clip(s1 - s0, 0.0, sg - s0)))
    straight = math.hypot(goal[0] - x0, goal[1] - y0)
    closed = straight - math.hypot(goal[0] - x1, goal[1] - y1)
    return RouteProgress(straight, float(np.clip(closed, 0.0, straight)))


def score(road: Road, trace: dict, ending: str, length: float, width: float,
          obstacle_id: int | None = None) -> dict:
    """The episode's score (episode_score's dict) with its ending and the first sample off
    the road; a crash scores 0."""
    lanelets = [road.lanelet(x, y, yaw) for x, y, yaw in zip(trace["x"], trace["y"],
                                                              trace["yaw"])]
    ego = EgoTrace(np.asarray(trace["t"]), np.asarray(trace["x"]), np.asarray(trace["y"]),
                   np.asarray(trace["yaw"]), np.asarray(trace["speed"]),
                   np.array([road.heading(k, x, y) for k, x, y in
                             zip(lanelets, trace["x"], trace["y"])]))
    off = next((i for i, (x, y, yaw) in enumerate(zip(trace["x"], trace["y"], trace["yaw"]))
                if not road.on_road(corners(x, y, yaw, length, width))), None)
    collision = (collision_geometry(road, trace, length, width, obstacle_id)
                 if ending == "collision" else None)
    result = episode_score(ego, collision, route_progress(road, trace, lanelets),
                           off is None and ending != "off_road", min_ttc(road, trace, lanelets,
                                                                         length),
                           goal_reached=ending == "goal")
    if ending == "crash":
        result["score"] = 0.0
    return {**result, "termination": ending,
            "off_road_time_s": None if off is None else float(trace["t"][off])}


def same_episode(a: dict, b: dict, tolerance: float = 1e-3) -> bool:
    """The same ending and states at the same time steps, each value within ``tolerance``
    (the records round positions to 1 mm)."""
    if a["ending"] != b["ending"] or len(a["states"]) != len(b["states"]):
        return False
    return all(ra[0] == rb[0] and np.allclose(ra[1:], rb[1:], rtol=0.0, atol=tolerance)
               for ra, rb in zip(a["states"], b["states"]))


def read_road(path: Path) -> Road | None:
    """The file's Road, None where the testbed cannot read it (the record stands unscored)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return Road(read_scenario(path))
    except ScenarioFileError:
        return None


def planner_trace(record: dict, until_step: int | None = None) -> dict:
    """The planner's driven states as trace columns (time from the start), up to a step."""
    rows = [r for r in record["states"] if until_step is None or r[0] <= until_step]
    k0, dt = record["initial_time_step"], record["dt"]
    cols = list(zip(*rows)) if rows else [[]] * 5
    return {"t": [(k - k0) * dt for k in cols[0]], "x": list(cols[1]), "y": list(cols[2]),
            "yaw": list(cols[3]), "speed": list(cols[4])}


def first_fix(record: dict) -> tuple[int, str] | None:
    """(planning step, error) of the first fix that engaged, or None: the installed planner
    raises that error there. Within one plan the projection check runs before the log line."""
    events = [(record.get("fix_first_step"), 0, FIX_ERRORS["projection_domain"]),
              (record.get("standstill_fix_first_step"), 1, FIX_ERRORS["standstill_log"])]
    events = [e for e in events if e[0] is not None]
    return (min(events)[0], min(events)[2]) if events else None


def installed(record: dict) -> dict:
    """The installed planner's episode derived from a --fix record (the module's docstring)."""
    first = first_fix(record)
    if first is None:
        return record
    step, error = first
    return {**record, "ending": "crash", "goal_reached": False, "collision": None,
            "no_feasible_trajectory": None,
            "states": [r for r in record["states"] if r[0] <= step],
            "crash": {"stage": "loop", "time_step": step, "reason": f"{error} (derived)",
                      "where": "reactive_planner.py plan"}}


def score_planner(road: Road | None, record: dict) -> dict:
    ending = record["ending"]
    row = {"file": record["file"], "ending": ending,
           "crash": (record.get("crash") or {}).get("reason"),
           "no_feasible_step": (record.get("no_feasible_trajectory") or {}).get("time_step")}
    if road is None or not record.get("states"):
        return {**row, "termination": ending, "score": 0.0, "at_fault": False}
    v = record.get("vehicle") or {}
    obstacle = (record.get("collision") or {}).get("obstacle_id")
    return {**row, **score(road, planner_trace(record), ending, v.get("length", 4.508),
                           v.get("width", 1.61), obstacle)}


def score_ours(road: Road, record: dict) -> dict:
    tr = record["trace"]
    k0, dt = tr["time_step"][0], record["dt"]
    trace = {"t": [(k - k0) * dt for k in tr["time_step"]], "x": tr["x"], "y": tr["y"],
             "yaw": tr["yaw"], "speed": tr["speed"]}
    return {"file": Path(record["file"]).name, "ending": record["termination"],
            "env_min_ttc_s": record.get("min_ttc_s"),
            **score(road, trace, record["termination"], *TESTBED_CAR)}


def ttc_agreement(rows: list[dict]) -> dict:
    """How often the TTC score from this script's leader rule equals the one from the env's
    own min_ttc_s (the rule's records carry it)."""
    same = sum(ttc_score(r["min_ttc_s"]) == ttc_score(r["env_min_ttc_s"]) for r in rows)
    return {"files": len(rows), "same_ttc_score": same}


def summary(rows: list[dict]) -> dict:
    endings = dict.fromkeys(ENDINGS, 0)
    for r in rows:
        endings[r["termination"]] = endings.get(r["termination"], 0) + 1
    left = sum(r.get("off_road_time_s") is not None for r in rows)
    return {"files": len(rows), "endings": endings,
            "at_fault": sum(bool(r.get("at_fault")) for r in rows),
            "left_road": left,
            "mean_score": float(np.mean([r["score"] for r in rows])) if rows else None}


def no_feasible_causes(records: list[dict]) -> dict:
    """Where the planner found no trajectory: how many at the start, and by the planner's
    counts at its last sampling level, how many with every sample kinematically infeasible,
    how many with some kinematically feasible sample that collided (obstacles or the road
    boundary), how many records without the counts."""
    events = [r["no_feasible_trajectory"] for r in records if r.get("no_feasible_trajectory")]
    counted = [e for e in events if "samples" in e]
    return {"episodes": len(events),
            "at_start": sum(e["time_step"] == r["initial_time_step"] for r in records
                            if (e := r.get("no_feasible_trajectory"))),
            "every_sample_kinematically_infeasible": sum(
                e["kinematically_infeasible"] == e["samples"] for e in counted),
            "some_feasible_all_colliding": sum(
                e["kinematically_infeasible"] < e["samples"] for e in counted),
            "without_counts": len(events) - len(counted),
            "by_constraint": {k: sum(e["by_constraint"].get(k, 0) for e in counted)
                              for k in sorted({k for e in counted for k in e["by_constraint"]})}}


def table(columns: dict[str, dict]) -> str:
    head = ["method", "files", *ENDINGS, "at-fault collisions", "left the road (any sample)",
            "mean score"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for name, s in columns.items():
        cells = [name, str(s["files"]), *(str(s["endings"].get(e, 0)) for e in ENDINGS),
                 str(s["at_fault"]), str(s["left_road"]), f"{s['mean_score']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("records", help="records.jsonl of a reactive_planner.py --fix run")
    p.add_argument("--scenarios", required=True, help="the folder of the scenario files")
    p.add_argument("--ours", help="records.jsonl of hrl-mujoco benchmark on the same files")
    p.add_argument("--installed", help="records.jsonl of a run without --fix (a check)")
    p.add_argument("--out", required=True, help="folder for scores.jsonl, table.md, summary.json")
    a = p.parse_args(argv)
    folder = Path(a.scenarios)
    if not folder.is_dir():
        fail(f"--scenarios {folder}: not a folder")
    fixed = read_jsonl(Path(a.records), "planner records")
    if any(not r.get("fixes") for r in fixed):
        fail(f"{a.records}: records of a run without --fix (give those to --installed)")
    ours = {Path(r["file"]).name: r for r in read_jsonl(Path(a.ours), "--ours records")
            if r.get("traffic", "replay") == "replay" and r.get("dynamics", "mujoco")
            == "mujoco"} if a.ours else {}
    rows = {"installed": [], "fixed": [], "ours": [], "ours_other_files": []}
    for record in fixed:
        road = read_road(folder / record["file"])
        rows["fixed"].append(score_planner(road, record))
        rows["installed"].append(score_planner(road, installed(record)))
        mine = ours.get(record["file"])
        if mine is not None and road is not None and mine.get("trace"):
            rows["ours"].append(score_ours(road, mine))
    planned = {r["file"] for r in fixed}
    for name, mine in sorted(ours.items()):
        road = read_road(folder / name) if name not in planned and mine.get("trace") else None
        if road is not None:
            rows["ours_other_files"].append(score_ours(road, mine))
    check = None
    if a.installed:
        actual = {r["file"]: r for r in read_jsonl(Path(a.installed), "--installed records")}
        derived = {r["file"]: installed(r) for r in fixed}
        both = sorted(f for f in actual if f in derived)
        same = [f for f in both if same_episode(actual[f], derived[f])]
        check = {"files": len(both), "identical": len(same),
                 "differ": [f for f in both if f not in same]}
    columns = {"reactive planner, as installed": summary(rows["installed"]),
               "reactive planner, with the fixes": summary(rows["fixed"])}
    if rows["ours"]:
        columns["testbed rule (MuJoCo car), same files"] = summary(rows["ours"])
        columns["testbed rule (MuJoCo car), every file it drove"] = summary(
            rows["ours"] + rows["ours_other_files"])
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "scores.jsonl", "w") as f:
        for name, group in rows.items():
            f.writelines(json.dumps({"method": name, **r}, default=float) + "\n"
                         for r in group)
    (out / "table.md").write_text(table(columns))
    agreement = ttc_agreement(rows["ours"]) if rows["ours"] else None
    (out / "summary.json").write_text(json.dumps(
        {"columns": columns, "installed_check": check, "ttc_vs_env": agreement,
         "no_feasible_trajectory": no_feasible_causes(fixed),
         "goal_at_start": sum(r["ending"] == "goal" and len(r["states"]) == 1 for r in fixed),
         "fix_engaged": {"projection_domain": sum(bool(r.get("fix_engaged")) for r in fixed),
                         "standstill_log": sum(bool(r.get("standstill_fix_engaged"))
                                               for r in fixed)},
         "files_with_another_time_step": sorted(r["file"] for r in fixed
                                                if r.get("dt") not in (None, 0.1))},
        indent=1) + "\n")
    print(table(columns), end="")
    if check is not None:
        print(f"installed check: {check['identical']} of {check['files']} files identical")
    if agreement is not None:
        print(f"TTC score as from the env's min_ttc_s: {agreement['same_ttc_score']} of "
              f"{agreement['files']} rule episodes")


if __name__ == "__main__":
    main()
