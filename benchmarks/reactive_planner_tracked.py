"""commonroad-reactive-planner's driven trajectories (benchmarks/reactive_planner.py's records)
tracked by the testbed's PID pair on MuJoCo, single-track and kinematic models, among the
replayed traffic: how far a trajectory planned on a kinematic model holds on contact physics.

    .venv/bin/python benchmarks/reactive_planner_tracked.py PLANNER/records.jsonl \\
        --scenarios REAL_SET --out DIR [--dynamics mujoco,single_track,kinematic] \\
        [--vehicle bmw_320i] [--set FIELD=VALUE ...] [--workers 2] [--seed 0]

Each file's planner states are a TrajectoryFollower's trajectory
(hrl_mujoco/agent/trajectory_follower.py) in the env (one episode, the seed given); the
episode ends by the env's own endings and is scored by its own records. Past the
trajectory's last state the car brakes to rest there (a planner episode that stopped
without a trajectory, or crashed, is tracked up to there). Left out, and counted: files where
the planner drove no state past the start, and files of another time step than the planner's
0.1 s (its states index the file's time steps wrongly there).

Writes into DIR: ``units/<model>/<file>.json`` (one record per file and model, kept: a
second run reads them), ``records.jsonl`` (every record, files named relative to the set),
``table.md`` and ``summary.json`` (``summarise``), ``settings.json`` (a later run into DIR
with other settings is refused).
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

# The scripts of this folder run as `python benchmarks/NAME.py`: this one's folder is on the path.
from reactive_planner_compare import fail, read_jsonl

PLANNER_DT = 0.1  # s, the planner's time step (its states are 0.1 s apart whatever the file's)
MODELS = ("mujoco", "single_track", "kinematic")
TRACKED_ENDINGS = ("goal", "collision", "off_road", "loss_of_control", "physics", "timeout")
PLANNER_ENDINGS = ("goal", "collision", "timeout", "no_feasible_trajectory", "crash")
# The planner's endings the env has too: a tracked episode can end the same way.
ENV_LIKE = ("goal", "collision", "timeout")
NEAR_CLEARANCE = 0.1  # m: a planned pass nearer than this to the vehicle hit is a near one
WIDE_LATERAL = 0.3  # m: a lateral error larger than this to the planned path is a wide one
END_SLACK = 1e-6  # s: an ending at the trajectory's last time counts as within it
DIGITS = 4


def plan_figures(states: list[list[float]]) -> dict[str, float | None]:
    """What the trajectory asks of the car: the largest lateral acceleration (speed times yaw
    rate, m/s^2), acceleration and deceleration (m/s^2) and curvature (1/m, at speeds of at
    least 1 m/s) between its states."""
    rows = np.asarray(states, dtype=float)
    if len(rows) < 2:
        return {"plan_max_lateral_accel": None, "plan_max_accel": None,
                "plan_max_decel": None, "plan_max_curvature": None}
    dt = np.diff(rows[:, 0]) * PLANNER_DT
    yaw_rate = np.angle(np.exp(1j * np.diff(rows[:, 3]))) / dt
    speed = 0.5 * (rows[1:, 4] + rows[:-1, 4])
    accel = np.diff(rows[:, 4]) / dt
    moving = speed >= 1.0
    return {"plan_max_lateral_accel": float(np.max(np.abs(speed * yaw_rate))),
            "plan_max_accel": float(max(np.max(accel), 0.0)),
            "plan_max_decel": float(max(-np.min(accel), 0.0)),
            "plan_max_curvature": (float(np.max(np.abs(yaw_rate[moving] / speed[moving])))
                                   if moving.any() else 0.0)}


def planned_clearance(env: Any, trajectory: Any, obstacle: int, box: tuple[float, float]
                      ) -> float:
    """The least distance [m] between the planner's car (``box``: length, width, centred on
    its states) and obstacle ``obstacle`` of the env's replay over the trajectory's states, each
    at the time of its state while the obstacle exists (0 where they touch; inf if never)."""
    import shapely

    def rectangle(x: float, y: float, yaw: float, length: float, width: float):
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([[0.5, 0.5], [0.5, -0.5], [-0.5, -0.5], [-0.5, 0.5]]) * (length, width)
        return shapely.Polygon(np.array([x, y]) + local @ np.array([[c, s], [-s, c]]))

    replay, o = env.physics.replay, env.scenario.obstacles[obstacle]
    per_step = env.config.vehicle.physics_dt
    least = math.inf
    for t, x, y, yaw in zip(trajectory.time, trajectory.x, trajectory.y, trajectory.yaw):
        row = min(round(t / per_step), replay.steps - 1)
        if not replay.present[row, obstacle]:
            continue
        other = rectangle(float(replay.x[row, obstacle]), float(replay.y[row, obstacle]),
                          float(replay.yaw[row, obstacle]), o.length, o.width)
        least = min(least, rectangle(x, y, yaw, *box).distance(other))
    return least


def rounded(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, DIGITS) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    return value


def track_unit(planner: dict, scenario: str, model: str, fields: dict[str, Any], seed: int,
               done: str) -> dict[str, Any]:
    """One file on one model: the tracked episode's record (kept in ``done``)."""
    from hrl_mujoco.agent.trajectory_follower import (
        Trajectory,
        TrajectoryFollower,
        tracking_errors,
    )
    from hrl_mujoco.base.files import read_kept, write_json
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.config import ScenarioConfig
    from hrl_mujoco.studies.commonroad_study import run_episode

    kept = read_kept(Path(done), "tracked record") if Path(done).exists() else None
    if kept is not None:
        return kept
    out: dict[str, Any] = {"file": planner["file"], "dynamics": model,
                           "vehicle": fields.get("vehicle", "default"),
                           "traffic": "replay", "seed": seed,
                           "planner_ending": planner["ending"],
                           "planner_states": len(planner["states"])}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # elements not modelled: the env names them
            env = CommonRoadEnv(scenario=scenario, config=ScenarioConfig.from_overrides(
                **fields, dynamics=model))
        sc = env.scenario
        trajectory = Trajectory.from_states(planner["states"], sc.dt, sc.start.time_step)
        record = run_episode(env, seed, TrajectoryFollower(trajectory))
    except Exception as exc:  # noqa: BLE001  (one file's failure must not stop the set)
        out["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        write_json(Path(done), out)
        return out
    out.update({k: v for k, v in record.items() if not isinstance(v, list)})
    # A collision's bounce moves the car within its last control period: the errors are
    # measured on the driven states before that period's.
    driven = env.driven[:-1] if record["termination"] == "collision" else env.driven
    errors = tracking_errors(trajectory, driven, sc.dt, sc.start.time_step)
    if env.collision is not None:  # how near the plan itself came to the vehicle hit
        box = (planner["vehicle"]["length"], planner["vehicle"]["width"])
        errors["planned_clearance_m"] = planned_clearance(env, trajectory, env.collision[0],
                                                          box)
    out.update({"dt": sc.dt, "trajectory_end_s": trajectory.end_time,
                "ended_within_trajectory": record["time_s"] <= trajectory.end_time + END_SLACK,
                **errors, **plan_figures(planner["states"])})
    out = rounded(out)
    write_json(Path(done), out)
    return out


def select(planner: list[dict]) -> tuple[list[dict], dict[str, list[str]]]:
    """The planner's records to track, and the files left out by reason."""
    left: dict[str, list[str]] = {"no_state_past_the_start": [], "other_time_step": []}
    chosen = []
    for r in planner:
        if len(r.get("states") or []) < 2:
            left["no_state_past_the_start"].append(r["file"])
        elif r.get("dt") is not None and abs(r["dt"] - PLANNER_DT) > 1e-9:
            left["other_time_step"].append(r["file"])
        else:
            chosen.append(r)
    return chosen, left


def model_row(records: list[dict]) -> dict[str, Any]:
    ok = [r for r in records if "error" not in r]
    counts = Counter(r["termination"] for r in ok)
    scores = [r["score"] for r in ok]
    return {"files": len(records), "errors": len(records) - len(ok),
            **{e: counts[e] for e in TRACKED_ENDINGS},
            "at_fault": sum(1 for r in ok if r.get("at_fault")),
            "mean_score": float(np.mean(scores)) if scores else None}


def parted_measures(parted: list[dict], ramps: tuple[float, float]) -> dict[str, int]:
    """Counts over the files whose endings part: collisions where the plan itself came within
    NEAR_CLEARANCE of the vehicle hit, episodes whose plan brakes or accelerates harder than
    the speed reference's ramps (``ramps``: max_accel, max_decel), and whose largest lateral
    error exceeds WIDE_LATERAL."""
    max_accel, max_decel = ramps
    collisions = [r for r in parted if r["termination"] == "collision"]
    return {"collisions": len(collisions),
            "collisions_planned_within_clearance": sum(
                1 for r in collisions if (r.get("planned_clearance_m") or 0.0) < NEAR_CLEARANCE),
            "plan_decel_above_ramp": sum(1 for r in parted
                                         if (r.get("plan_max_decel") or 0.0) > max_decel),
            "plan_accel_above_ramp": sum(1 for r in parted
                                         if (r.get("plan_max_accel") or 0.0) > max_accel),
            "lateral_error_above": sum(1 for r in parted
                                       if (r.get("max_lateral_m") or 0.0) > WIDE_LATERAL)}


def spread(values: list[float]) -> dict[str, float | None]:
    """Median, 90th percentile and largest of ``values`` (None each without any)."""
    if not values:
        return {"median": None, "p90": None, "max": None}
    return {"median": float(np.median(values)), "p90": float(np.percentile(values, 90)),
            "max": float(np.max(values))}


def deviations(rows: list[dict]) -> dict[str, dict[str, float | None]]:
    """Over the tracked episodes: the spread of each one's largest lateral error [m], largest
    along-path error [m] and largest speed error [m/s] (magnitudes)."""
    def of(key: str) -> list[float]:
        return [abs(r[key]) for r in rows if r.get(key) is not None]

    return {"max_lateral_m": spread(of("max_lateral_m")), "max_along_m": spread(of("max_along_m")),
            "max_speed_error": spread(of("max_speed_error"))}


def summarise(records: list[dict], planner: dict[str, dict], scores: dict[str, float],
              models: tuple[str, ...], left: dict[str, list[str]],
              ramps: tuple[float, float]) -> dict[str, Any]:
    """Per model: the endings and mean score; against the planner's own episode: on how many
    files the ending is the same (of those whose planner ending the env has: goal, collision,
    timeout), the files where they part with their deviation figures, and where the planner
    stopped without a trajectory or crashed, how the tracked episodes end."""
    files = sorted({r["file"] for r in records})
    counts = Counter(planner[f]["ending"] for f in files)
    out: dict[str, Any] = {
        "files": len(files), "left_out": {k: len(v) for k, v in left.items()},
        "left_out_files": left,
        "planner": {"files": len(files), **{e: counts[e] for e in PLANNER_ENDINGS},
                    "mean_score": float(np.mean([scores[f] for f in files]))},
        "models": {}}
    for model in models:
        rows = [r for r in records if r["dynamics"] == model]
        comparable = [r for r in rows if r["planner_ending"] in ENV_LIKE and "error" not in r]
        same = [r for r in comparable if r["termination"] == r["planner_ending"]]
        parted = [r for r in comparable if r["termination"] != r["planner_ending"]]
        cut = [r for r in rows if r["planner_ending"] not in ENV_LIKE and "error" not in r]
        lat = [r["max_lateral_m"] for r in comparable if r.get("max_lateral_m") is not None]
        ending = {r["file"]: r["termination"] for r in rows if "error" not in r}
        out["models"][model] = {
            **model_row(rows),
            "comparable": len(comparable), "same_ending": len(same),
            "transitions": dict(Counter(f"{r['planner_ending']} -> {r['termination']}"
                                        for r in comparable)),
            "max_lateral_m_median": float(np.median(lat)) if lat else None,
            "max_lateral_m_p90": float(np.percentile(lat, 90)) if lat else None,
            "parted_measures": parted_measures(parted, ramps),
            "deviations": deviations([r for r in rows if "error" not in r]),
            "same_ending_as": {other: sum(1 for r in records if r["dynamics"] == other
                                          and ending.get(r["file"]) == r.get("termination"))
                               for other in models if other != model},
            "parted": [{k: r.get(k) for k in (
                "file", "planner_ending", "termination", "at_fault", "collision_kind",
                "time_s", "trajectory_end_s", "max_lateral_m", "max_lateral_step",
                "max_along_m", "max_speed_error", "planned_clearance_m", "plan_max_lateral_accel",
                "plan_max_decel", "plan_max_accel", "plan_max_curvature")} for r in parted],
            "planner_stopped": {
                "files": len(cut),
                "ended_within_trajectory": dict(Counter(
                    r["termination"] for r in cut if r["ended_within_trajectory"])),
                "ended_after_trajectory": dict(Counter(
                    r["termination"] for r in cut if not r["ended_within_trajectory"])),
                "collisions_after_trajectory_at_fault": sum(
                    1 for r in cut if not r["ended_within_trajectory"]
                    and r["termination"] == "collision" and r.get("at_fault"))}}
    return out


def table_markdown(summary: dict[str, Any]) -> str:
    head = ("| episodes | files | goal | collision (at fault) | off_road | loss_of_control | "
            "physics | timeout | no feasible trajectory | crash | mean score |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n")
    p = summary["planner"]
    lines = [(f"| reactive planner, its own kinematic episode | {p['files']} | {p['goal']} | "
             f"{p['collision']} | - | - | - | {p['timeout']} | "
             f"{p['no_feasible_trajectory']} | {p['crash']} | {p['mean_score']:.1f} |")]
    for model, m in summary["models"].items():
        score = "-" if m["mean_score"] is None else f"{m['mean_score']:.1f}"
        lines.append(f"| tracked on {model} | {m['files']} | {m['goal']} | {m['collision']} "
                     f"({m['at_fault']}) | {m['off_road']} | {m['loss_of_control']} | "
                     f"{m['physics']} | {m['timeout']} | - | - | {score} |")
    same = ["", ("| model | planner ending goal/collision/timeout | same ending | "
                "median of max lateral error [m] | 90th percentile [m] | run errors |"),
            "| --- | --- | --- | --- | --- | --- |"]
    for model, m in summary["models"].items():
        med = "-" if m["max_lateral_m_median"] is None else f"{m['max_lateral_m_median']:.2f}"
        p90 = "-" if m["max_lateral_m_p90"] is None else f"{m['max_lateral_m_p90']:.2f}"
        same.append(f"| {model} | {m['comparable']} | {m['same_ending']} | {med} | {p90} | "
                    f"{m['errors']} |")
    left = summary["left_out"]
    note = (f"\nLeft out: {left['no_state_past_the_start']} files where the planner drove no "
            f"state past the start, {left['other_time_step']} of another time step than the "
            f"planner's 0.1 s.\n")
    return head + "\n".join(lines) + "\n" + "\n".join(same) + "\n" + note


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("records", type=Path, help="the planner's records.jsonl")
    ap.add_argument("--scenarios", type=Path, required=True, help="the folder of the files")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--scores", type=Path, default=None,
                    help="the planner's scores.jsonl (default: beside the records)")
    ap.add_argument("--dynamics", default=",".join(MODELS))
    ap.add_argument("--vehicle", default="bmw_320i",
                    help="the testbed's vehicle (default: CommonRoad's BMW 320i, the planner's)")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a scenario field of every episode, e.g. max_decel=8")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    models = tuple(m.strip() for m in a.dynamics.split(","))
    for m in models:
        if m not in MODELS:
            fail(f"--dynamics: unknown model '{m}' (choose from {', '.join(MODELS)})")
    if not a.scenarios.is_dir():
        fail(f"--scenarios {a.scenarios}: not a folder")
    if a.workers < 1:
        fail(f"--workers must be >= 1, got {a.workers}")
    planner = read_jsonl(a.records, "planner records")
    score_path = a.scores or a.records.with_name("scores.jsonl")
    scores = {r["file"]: r["score"] for r in read_jsonl(score_path, "planner scores")
              if r.get("method") == "fixed"}
    chosen, left = select(planner)
    missing = [r["file"] for r in chosen if not (a.scenarios / r["file"]).is_file()]
    if missing:
        fail(f"--scenarios {a.scenarios}: {len(missing)} of the records' files are not there "
             f"(the first: {missing[0]})")

    from hrl_mujoco.base.files import json_safe, write_json, write_text
    from hrl_mujoco.envs.config import ScenarioConfig
    from hrl_mujoco.envs.scenarios import parse_set
    from hrl_mujoco.studies.runner import Unit, run_units

    try:
        fields = {**parse_set(a.set), "vehicle": a.vehicle}
        if "dynamics" in fields:
            fail("--set dynamics=...: use --dynamics")
        control = ScenarioConfig.from_overrides(**fields).control  # a bad field: one line, now
    except ValueError as exc:
        fail(str(exc))

    settings = {"fields": fields, "seed": a.seed}
    kept = a.out / "settings.json"
    if kept.is_file() and json.loads(kept.read_text()) != json.loads(json.dumps(settings)):
        fail(f"--out {a.out} holds a run with other settings (settings.json): use another --out")
    write_json(kept, settings)
    units = []
    for model in models:
        for r in chosen:
            done = a.out / "units" / model / f"{Path(r['file']).stem}.json"
            units.append(Unit(f"{r['file']} {model}", (r, str(a.scenarios / r["file"]), model,
                                                        fields, a.seed, str(done)), done))
    records = run_units(units, track_unit, "local", a.workers, desc="tracked")
    write_text(a.out / "records.jsonl", "".join(
        json.dumps(json_safe(r), allow_nan=False) + "\n" for r in records))
    summary = summarise(records, {r["file"]: r for r in planner}, scores, models, left,
                        (control.max_accel, control.max_decel))
    summary.update(fields=fields, seed=a.seed, traffic="replay")
    write_json(a.out / "summary.json", summary)
    write_text(a.out / "table.md", table_markdown(summary))
    print((a.out / "table.md").read_text(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
