"""Can a rigid car drive the tight junction turns of a set's routes at all, and how fast do the
files' own drivers take them?

    python benchmarks/bend_lines.py results/commonroad/benchmark/set/real [--workers 2] \
        [--records results/commonroad/benchmark/real_pdm_planner/records.csv] \
        --out results/commonroad/benchmark/real_pdm_planner/bend_lines.md

For every file, the ego's route (its lane from the start: LaneNetwork.lane_polyline, the
route's successors) and the route's bends tighter than BEND_CURVATURE where the body of a car
rolling without sliding, its centre on the centre line, puts a corner off the drivable area
(hrl_mujoco/agent/bend_lattice.py ``tight_bends``; the env's test: every corner inside it). For
each such bend:

- the planner's own paths: whether the rolling body stays on the road on the centre line
  offset by each of the planner's LATERAL_OFFSETS to either side, through the bend;
- a rigid car's own line (``search_line``: the rear axle's arcs within STEER_SHARE of the
  steering limit, the curvature changing by at most KAPPA_STEP per LATTICE_STEP, from the
  centre line BEND_LEAD before the bend to BEND_TAIL past it): the largest of MARGINS with
  which a line keeps every corner that far inside the road, that line's tightest curvature,
  and the speed the planner's bend law allows on it (planner_speed.py ``allowed_speeds``:
  v^2 kappa within LATERAL_LIMIT) against the centre line's;
- where no such line is found, whether one is at the car's own limit (LIMIT_SHARE of the
  steering limit, LIMIT_KAPPA_STEP, the corners on the road);
- the recorded cars (CommonRoad type ``car``) whose track passes the bend (a sample of their
  own bend within ROUTE_NEAR of it, moving faster than MIN_SPEED): their number, their median
  speed and their median lateral acceleration v^2 kappa there (the track's kappa measured as
  benchmarks/bend_footprints.py measures it).

With ``--records`` (a benchmark's records.csv) the planner's ending on the file with replay
traffic on MuJoCo.
"""

from __future__ import annotations

import argparse
import csv
import functools
import importlib.util
from multiprocessing import Pool
from pathlib import Path

import numpy as np

MARGINS = (0.15, 0.05, 0.0)  # m: a line's corners this far inside the road, largest first
# The car's own limit: the full steering angle, the curvature free to change within a metre
# (a car at walking pace steers so), the corners on the road's edge at most.
LIMIT_SHARE, LIMIT_KAPPA_STEP = 1.0, 0.25
COMFORT_LATERAL = 4.89  # m/s^2, nuPlan's comfort bound on lateral acceleration (docs/scoring.md)


@functools.cache
def _footprints():
    """benchmarks/bend_footprints.py (a script beside this one): its track measures."""
    spec = importlib.util.spec_from_file_location(
        "bend_footprints", Path(__file__).with_name("bend_footprints.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def offset_passes(lane, road, car, lo: float, hi: float, offset: float) -> bool:
    """Whether the rolling body on ``lane``'s centre line offset by ``offset`` keeps every
    corner on ``road`` from BEND_LEAD before the bend [lo, hi] to BEND_TAIL past it."""
    from hrl_mujoco.agent.bend_lattice import (
        BEND_LEAD,
        BEND_TAIL,
        LATTICE_STEP,
        body_leaves_road,
    )

    s = np.arange(max(lo - BEND_LEAD, 0.0), min(hi + BEND_TAIL, lane.length), LATTICE_STEP)
    return not body_leaves_road(lane, road, s, car, offset)


def bend_speed(line_points: np.ndarray) -> float:
    """The lowest speed [m/s] the planner's bend law allows along a line (N x 2)."""
    from hrl_mujoco.envs.commonroad.lanes import Polyline

    line = Polyline(line_points)
    return _lowest_allowed(line, 0.0, line.length)


def _lowest_allowed(lane, lo: float, hi: float) -> float:
    """The lowest speed [m/s] the planner's bend law allows on ``lane`` between lo and hi."""
    from hrl_mujoco.agent.planner_speed import allowed_speeds

    grid, allowed = allowed_speeds(lane)
    inside = (grid >= lo) & (grid <= hi)
    return float(allowed[inside].min() if inside.any() else np.interp(lo, grid, allowed))


def recorded_in_bend(sc, bend_xy: np.ndarray, b: float) -> list[tuple[float, float]]:
    """(median speed [m/s], median lateral acceleration [m/s^2]) in the bend of each recorded
    car whose own bend passes within ROUTE_NEAR of ``bend_xy``."""
    bf = _footprints()
    out = []
    for o in sc.obstacles:
        if o.static or o.kind != "car":
            continue
        t = bf.track_bend(o, b)
        if t is None:
            continue
        bend, speed, kappa = t["bend"], t["speed"], t["kappa"]
        if not bf._near(np.stack([t["x"][bend], t["y"][bend]], axis=1), bend_xy):
            continue
        out.append((float(np.median(speed[bend])),
                    float(np.median(speed[bend] ** 2 * np.abs(kappa[bend])))))
    return out


def file_bends(file: str) -> dict:
    """The route's tight bends of one file where the centre line leaves the road, each with
    the planner's offsets, a lattice line and the recorded cars through it."""
    import warnings

    from hrl_mujoco.agent.bend_lattice import (
        BEND_LEAD,
        BEND_TAIL,
        Vehicle,
        centre_curvature,
        search_line,
        tight_bends,
    )
    from hrl_mujoco.agent.commonroad_planner import LATERAL_OFFSETS
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError
    from hrl_mujoco.envs.config import ScenarioConfig

    config = ScenarioConfig.from_overrides(dynamics="kinematic")  # the route only: no physics
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = CommonRoadEnv(scenario=file, config=config)
    except ScenarioFileError as exc:
        return {"file": Path(file).name, "error": str(exc)}
    env.reset(seed=0)
    sc, lane = env.scenario, env.lane
    car = Vehicle.of(env.vehicle, env.physics.ego_half_extents)
    ego = env.physics.ego()
    s0 = lane.project(ego.x, ego.y)[0]
    bends = []
    for lo, hi in tight_bends(lane, sc.road, car, s0, lane.length):
        s = np.arange(lo, hi + 1e-9, 0.5)
        bend_xy = np.stack([np.interp(s, lane.s, lane.points[:, 0]),
                            np.interp(s, lane.s, lane.points[:, 1])], axis=1)
        s_a, s_b = max(lo - BEND_LEAD, s0), min(hi + BEND_TAIL, lane.length)
        start = (*lane.point(s_a), lane.heading(s_a), 0.0)
        margin, line = None, None
        for m in MARGINS:
            line = search_line(lane, sc.road, car, start, s_b, m)
            if line is not None:
                margin = m
                break
        at_limit = line is not None or search_line(
            lane, sc.road, Vehicle.of(env.vehicle, env.physics.ego_half_extents, LIMIT_SHARE),
            start, s_b, 0.0, LIMIT_KAPPA_STEP) is not None
        offsets = [0.0] + [side * o for o in LATERAL_OFFSETS for side in (1.0, -1.0)]
        bends.append({
            "s": (float(lo), float(hi)),
            "curvature": float(np.abs(centre_curvature(lane, s, car.b)).max()),
            "offsets": [o for o in offsets if offset_passes(lane, sc.road, car, lo, hi, o)],
            "margin": margin,
            "at_limit": at_limit,
            "line_curvature": None if line is None else float(np.abs(line[:, 3]).max()),
            "centre_speed": _lowest_allowed(lane, lo, hi),
            "line_speed": None if line is None else bend_speed(line[:, :2]),
            "recorded": recorded_in_bend(sc, bend_xy, car.b)})
    env.close()
    return {"file": Path(file).name, "scenario_id": sc.scenario_id, "bends": bends}


def endings(records: str | None) -> dict[str, str]:
    """scenario id -> the planner's ending with replay traffic on MuJoCo."""
    if records is None:
        return {}
    return {r["scenario_id"]: r["termination"] for r in csv.DictReader(open(records))
            if r.get("dynamics") == "mujoco" and r.get("traffic") == "replay"}


def _median(values: list[float], digits: int = 1) -> str:
    return f"{np.median(values):.{digits}f}" if values else "-"


def summary(found: list[dict], ended: dict[str, str]) -> list[str]:
    from hrl_mujoco.agent.planner_speed import LATERAL_LIMIT

    read = [d for d in found if "bends" in d]
    bends = [(d, b) for d in read for b in d["bends"]]
    with_line = [b for _, b in bends if b["margin"] is not None]
    by_margin = ", ".join(f"{sum(b['margin'] == m for b in with_line)} with {m:.2f} m"
                          for m in MARGINS)
    cars = [c for _, b in bends for c in b["recorded"]]
    files = sorted({d["scenario_id"] for d, _ in bends})
    blocked = sorted({d["scenario_id"] for d, b in bends if b["margin"] is None})
    impassable = sorted({d["scenario_id"] for d, b in bends if not b["at_limit"]})
    lines = [
        (f"- files read: {len(read)} (refused: {len(found) - len(read)}); route bends tighter "
        f"than the threshold where the rolling body on the centre line leaves the road: "
        f"{len(bends)} in {len(files)} files"),
        (f"- of these bends, a constant offset of the planner's keeps the body on the road in "
        f"{sum(bool(b['offsets']) for _, b in bends)}; a rigid car's line keeps it on in "
        f"{len(with_line)} ({by_margin}), none in {len(bends) - len(with_line)} "
        f"({len(blocked)} files); at the car's own limit (the full steering angle, the "
        f"curvature free within a metre) none in {sum(not b['at_limit'] for _, b in bends)} "
        f"({len(impassable)} files)"),
        (f"- the planner's bend law (v^2 kappa within {LATERAL_LIMIT} m/s^2), median over the "
        f"bends: {_median([b['centre_speed'] for _, b in bends if b['centre_speed']])} m/s on "
        f"the centre line, {_median([b['line_speed'] for b in with_line])} m/s on the lines; "
        f"lines' tightest curvature median {_median([b['line_curvature'] for b in with_line], 2)} "
        f"1/m"),
        (f"- recorded cars through these bends: {len(cars)}, median speed "
        f"{_median([c[0] for c in cars])} m/s, median lateral acceleration "
        f"{_median([c[1] for c in cars])} m/s^2 ({sum(c[1] > COMFORT_LATERAL for c in cars)} "
        f"above nuPlan's comfort bound {COMFORT_LATERAL})")]
    if ended:
        missed = [f for f in files if ended.get(f) != "goal"]
        lines.append(f"- the planner (MuJoCo, replay) without the goal: {len(missed)} of these "
                     f"{len(files)} files, {sum(ended.get(f) != 'goal' for f in blocked)} of "
                     f"the {len(blocked)} with a bend no line gets through, "
                     f"{sum(ended.get(f) != 'goal' for f in impassable)} of the "
                     f"{len(impassable)} with one not even at the car's limit")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="a folder of CommonRoad files (.xml, .xml.gz)")
    parser.add_argument("--records", help="a benchmark's records.csv: the planner's endings")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, scenario_files

    try:
        files = [str(p) for p in scenario_files(a.folder)]
    except ScenarioFileError as exc:
        parser.error(str(exc))
    if a.records is not None and not Path(a.records).is_file():
        parser.error(f"--records {a.records}: no such file (give a benchmark's records.csv)")
    with Pool(a.workers) as pool:
        found = pool.map(file_bends, files)
    ended = endings(a.records)
    lines = summary(found, ended)
    out = [(f"# The route's tight bends: the planner's paths, a rigid car's own line and the "
           f"files' drivers ({Path(a.folder).name})\n"),
           "From `benchmarks/bend_lines.py` (its docstring says how).\n",
           *lines, "",
           ("| file | planner (MuJoCo, replay) | bend [m along the route] | centre line's "
           "curvature [1/m] | planner's offsets on the road [m] | a line's margin [m] "
           "| its tightest curvature [1/m] | a line at the car's limit "
           "| bend law's speed: centre / line [m/s] "
           "| recorded cars | their speed [m/s] | their lateral acceleration [m/s^2] |"),
           "| --- | --- | --- | ---: | --- | ---: | ---: | --- | --- | ---: | ---: | ---: |"]
    for d in found:
        if "error" in d:
            out.append(f"| {d['file']} | refused: {d['error']} |" + " |" * 10)
            continue
        for b in d["bends"]:
            line = "none" if b["margin"] is None else f"{b['margin']:.2f}"
            tight = "-" if b["line_curvature"] is None else f"{b['line_curvature']:.2f}"
            speeds = (f"{b['centre_speed'] or 0.0:.1f} / "
                      + ("-" if b["line_speed"] is None else f"{b['line_speed']:.1f}"))
            offsets = ", ".join(f"{o:+.1f}" for o in b["offsets"]) or "none"
            out.append(f"| {d['scenario_id']} | {ended.get(d['scenario_id'], '')} "
                       f"| {b['s'][0]:.0f}-{b['s'][1]:.0f} | {b['curvature']:.2f} | {offsets} "
                       f"| {line} | {tight} | {'yes' if b['at_limit'] else 'no'} | {speeds} "
                       f"| {len(b['recorded'])} "
                       f"| {_median([c[0] for c in b['recorded']])} "
                       f"| {_median([c[1] for c in b['recorded']])} |")
    Path(a.out).write_text("\n".join(out) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
