"""The files' own drivers through tight bends, with a rigid car's body on their tracks.

    python benchmarks/bend_footprints.py results/commonroad/benchmark/set/real [--workers 2] \
        [--records results/commonroad/benchmark/real_pdm_planner/records.csv] \
        [--dc-python DC_VENV/bin/python] \
        --out results/commonroad/benchmark/real_pdm_planner/bend_footprints.md

For every recorded car (CommonRoad's obstacle type ``car``) of every file of the folder, the
samples of its track where it moves faster than MIN_SPEED through a bend tighter than
BEND_CURVATURE (the track's heading turn over +- b along it, over 2 b: the planner's forecast
measures a bend so; where the car stands its last direction is kept) are its bend. Four
footprints are placed on that track and tested against the file's drivable area, the env's
(the lanelets' union, each polygon grown by 5 cm: reader.py ``drivable_area``), as the env
tests the ego (every corner inside it) and as whole boxes:

- ``recorded``: the car's own box along its recorded orientation (the file as it stands);
- ``ego along motion``: the ego's box (the default vehicle) along the track's direction;
- ``ego rolling``: the ego's box with its centre on the track, turned out of the bend by
  atan(b kappa), the body of a car that rolls without sliding (the planner forecast's
  footprint, planner_forecast.py);
- ``ego rear axle``: the ego's rear axle on the track, its body along the track's direction.

A car counts for a footprint when a corner of it leaves the road somewhere in the car's bend.
Counts are per file: some files of one recording hold the same cars (CHN_Sha-1_1 and -13_x,
for one). It also gives the recorded orientation against the track's direction (median over the bend,
degrees, + where the body points out of the bend), and, with ``--records`` (a benchmark's
records.csv), the planner's ending on the file with replay traffic on MuJoCo. With
``--dc-python`` (the drivability checker's venv, benchmarks/offroad_crosscheck.py) the cars
through a bend of the ego's route are checked from outside as well: their ``recorded`` and
``ego rolling`` footprints in the bend against CommonRoad's own road boundary (``checked``).
"""

from __future__ import annotations

import argparse
import csv
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from hrl_mujoco.agent.bend_lattice import BEND_CURVATURE, centre_curvature

MIN_SPEED = 2.0  # m/s: a standing car's heading from its positions is noise
STANDING_STEP = 0.01  # m per sample: a car moving less stands (its direction is kept)
ROUTE_NEAR = 1.5  # m: a track's bend this near the route's tight bend takes that bend
FOOTPRINTS = ("recorded", "ego along motion", "ego rolling", "ego rear axle")
AREA_TOLERANCE = 0.01  # m^2: less of a box outside the road is the polygons' rounding
CHECKED = ("recorded", "ego rolling")  # the footprints CommonRoad's checker tests (--dc-python)


def _off_road(road, x, y, yaw, half: tuple[float, float], where: np.ndarray) -> float | None:
    """The largest distance [m] of a corner outside ``road`` over the samples ``where``; None
    where every corner stays on it."""
    import shapely

    hx, hy = half
    c, s = np.cos(yaw[where]), np.sin(yaw[where])
    worst = None
    for fx, fy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        cx = x[where] + fx * c - fy * s
        cy = y[where] + fx * s + fy * c
        out = ~shapely.contains_xy(road, cx, cy)
        if out.any():
            far = float(shapely.distance(shapely.points(cx[out], cy[out]), road).max())
            worst = far if worst is None else max(worst, far)
    return worst


def _area_off(road, x, y, yaw, half: tuple[float, float], where: np.ndarray) -> float | None:
    """The largest area [m^2] of the whole box outside ``road`` over the samples ``where``
    (CommonRoad's checker tests the box, the env its corners: a road corner can reach into the
    box between its corners); None where the road covers every box."""
    import shapely

    hx, hy = half
    local = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])
    worst = None
    for px, py, pyaw in zip(x[where], y[where], yaw[where], strict=True):
        c, s = np.cos(pyaw), np.sin(pyaw)
        box = shapely.Polygon(np.array([px, py]) + local @ np.array([[c, s], [-s, c]]))
        out = box.difference(road).area
        if out > AREA_TOLERANCE:
            worst = out if worst is None else max(worst, out)
    return worst


def _moving_direction(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The track's direction [rad] at each sample from its positions (numpy's gradient); where
    the car stands (it moves less than STANDING_STEP between samples) the last direction it
    moved in, else (standing from the start) the first: a standing car's position gradient is
    0, whose angle would make a stop look like a bend."""
    dx, dy = np.gradient(x), np.gradient(y)
    moving = np.hypot(dx, dy) > STANDING_STEP
    direction = np.arctan2(dy, dx)
    if not moving.any():
        return np.zeros_like(x)
    last = np.maximum.accumulate(np.where(moving, np.arange(len(x)), -1))
    last[last < 0] = np.flatnonzero(moving)[0]
    return direction[last]


def track_bend(o, b: float) -> dict | None:
    """A recorded track's positions ``x``, ``y``, its ``speed``, ``direction`` (unwrapped)
    and curvature ``kappa`` (its direction's turn over +- ``b`` along it, over 2 b) per
    sample, and its ``bend`` (the samples tighter than BEND_CURVATURE, faster than
    MIN_SPEED); None where it has no bend (fewer than 3 such samples)."""
    x, y = np.asarray(o.x, float), np.asarray(o.y, float)
    if len(x) < 3:
        return None
    step = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate([[0.0], np.cumsum(step)])
    dt = np.diff(np.asarray(o.times, float))
    speed = np.concatenate([[0.0], step / np.maximum(dt, 1e-9)])
    direction = np.unwrap(_moving_direction(x, y))
    kappa = (np.interp(s + b, s, direction) - np.interp(s - b, s, direction)) / (2.0 * b)
    bend = (np.abs(kappa) > BEND_CURVATURE) & (speed > MIN_SPEED)
    if bend.sum() < 3:
        return None
    return {"x": x, "y": y, "speed": speed, "direction": direction, "kappa": kappa,
            "bend": bend}


def car_in_bends(o, road, ego_half: tuple[float, float], b: float) -> dict | None:
    """One recorded car's bend and its footprints' largest distance off the road (None: on
    it); None where the car has no bend."""
    t = track_bend(o, b)
    if t is None:
        return None
    x, y, direction, kappa, bend = t["x"], t["y"], t["direction"], t["kappa"], t["bend"]
    yaw = np.asarray(o.yaw, float)
    rolling = direction - np.arctan(b * kappa)
    rear_x, rear_y = x + b * np.cos(direction), y + b * np.sin(direction)
    out_of_bend = -np.angle(np.exp(1j * (yaw - direction)))[bend] * np.sign(kappa[bend])
    poses = {"recorded": (x, y, yaw, (0.5 * o.length, 0.5 * o.width)),
             "ego along motion": (x, y, direction, ego_half),
             "ego rolling": (x, y, rolling, ego_half),
             "ego rear axle": (rear_x, rear_y, direction, ego_half)}
    return {"id": o.id, "samples": int(bend.sum()),
            "bend_xy": np.stack([x[bend], y[bend]], axis=1),
            "curvature": float(np.median(np.abs(kappa[bend]))),
            "orientation_out_deg": float(np.degrees(np.median(out_of_bend))),
            "rolling_out_deg": float(np.degrees(np.median(np.arctan(b * np.abs(kappa[bend]))))),
            "off": {name: _off_road(road, px, py, pyaw, half, bend)
                    for name, (px, py, pyaw, half) in poses.items()},
            "area_off": {name: _area_off(road, px, py, pyaw, half, bend)
                         for name, (px, py, pyaw, half) in poses.items()},
            # the bend's poses of each footprint, for CommonRoad's checker (``checked``)
            "poses": {name: {"x": px[bend].tolist(), "y": py[bend].tolist(),
                             "yaw": pyaw[bend].tolist(), "half": half}
                      for name, (px, py, pyaw, half) in poses.items()}}


def route_bend(lane, b: float) -> np.ndarray:
    """The points (N x 2) of the ego's lane (its route's centre line) in bends tighter than
    BEND_CURVATURE, the curvature measured as for the tracks."""
    s = np.arange(0.0, lane.length, 0.5)
    tight = np.abs(centre_curvature(lane, s, b)) > BEND_CURVATURE
    return np.stack([np.interp(s[tight], lane.s, lane.points[:, 0]),
                     np.interp(s[tight], lane.s, lane.points[:, 1])], axis=1)


def file_bends(file: str) -> dict:
    """Every recorded car through a tight bend in one file, and whether it takes a bend of the
    ego's route (its bend within ROUTE_NEAR of the route's tight bends)."""
    import warnings

    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError
    from hrl_mujoco.envs.config import ScenarioConfig

    config = ScenarioConfig.from_overrides(dynamics="kinematic")  # the route only: no physics
    vehicle = config.vehicle_params
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = CommonRoadEnv(scenario=file, config=config)
    except ScenarioFileError as exc:
        return {"file": Path(file).name, "error": str(exc)}
    env.reset(seed=0)
    sc, route = env.scenario, route_bend(env.lane, vehicle.b)
    cars = []
    for o in sc.obstacles:
        if o.static or o.kind != "car":
            continue
        c = car_in_bends(o, sc.road, (0.5 * vehicle.length, 0.5 * vehicle.width), vehicle.b)
        if c is not None:
            c["on_route"] = bool(len(route)) and _near(c.pop("bend_xy"), route)
            cars.append(c)
    env.close()
    return {"file": Path(file).name, "path": file, "scenario_id": sc.scenario_id,
            "cars": cars, "route_bend": bool(len(route))}


def _near(points: np.ndarray, route: np.ndarray) -> bool:
    """Whether any of ``points`` lies within ROUTE_NEAR of a point of ``route``."""
    gaps = np.linalg.norm(points[:, None, :] - route[None, :, :], axis=2)
    return bool((gaps < ROUTE_NEAR).any())


def checked(found: list[dict], dc_python: str) -> None:
    """CommonRoad's drivability checker on the CHECKED footprints of the cars through a bend of
    the ego's route: each car's bend poses as one episode of benchmarks/offroad_crosscheck.py's
    samples, checked by that script in the checker's venv (``--check``). Sets each such car's
    ``checker[name]``: whether the footprint meets the checker's road boundary (lane ends open,
    its default) anywhere in the bend (None where the checker could not build the boundary)."""
    import gzip
    import json
    import shutil
    import subprocess
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix="bend_footprints_"))
    samples, order = tmp / "samples.jsonl", []
    with samples.open("w") as out:
        for d in found:
            cars = [c for c in d.get("cars", []) if c["on_route"]]
            if not cars:
                continue
            xml = d["path"]
            if xml.endswith(".gz"):  # the checker's reader takes plain XML
                xml = str(tmp / Path(xml).name[:-3])
                Path(xml).write_bytes(gzip.decompress(Path(d["path"]).read_bytes()))
            for c in cars:
                for name in CHECKED:
                    p = c["poses"][name]
                    out.write(json.dumps({
                        "scenario_file": xml, "scenario_id": d["scenario_id"],
                        "termination": "bend", "time_s": 0.0, "start_speed": 0.0,
                        "half_length": p["half"][0], "half_width": p["half"][1],
                        "t": list(range(len(p["x"]))), "x": p["x"], "y": p["y"],
                        "yaw": p["yaw"]}) + "\n")
                    order.append((c, name))
    result = tmp / "checked.json"
    subprocess.run([dc_python, str(Path(__file__).with_name("offroad_crosscheck.py")),
                    "--check", str(samples), "--out", str(result)], check=True)
    rows = json.loads(result.read_text())["per_file"]
    shutil.rmtree(tmp)
    for (c, name), r in zip(order, rows, strict=True):
        verdict = r.get("default")  # absent where the checker could not build the boundary
        c.setdefault("checker", {})[name] = None if verdict is None else verdict["leaves_road"]
        # which contour of the lanelets' union the first such footprint meets (outer: the
        # road's edge; inner: a hole or sliver inside the road)
        c.setdefault("checker_contour", {})[name] = None if verdict is None else verdict["contour"]


def endings(records: str | None) -> dict[str, str]:
    """scenario_id -> the planner's ending on MuJoCo with replay traffic, from a records.csv."""
    if records is None:
        return {}
    with open(records, newline="") as f:
        return {r["scenario_id"]: r["termination"] for r in csv.DictReader(f)
                if r["dynamics"] == "mujoco" and r["traffic"] == "replay" and r["termination"]}


def summary(found: list[dict], ended: dict[str, str]) -> list[str]:
    read = [d for d in found if "error" not in d]
    cars = [c for d in read for c in d["cars"]]
    on_route = [c for c in cars if c["on_route"]]
    lines = [(f"- files read: {len(read)} (refused: {len(found) - len(read)}); the ego's route "
              f"with a bend tighter than {BEND_CURVATURE} 1/m: "
              f"{sum(d['route_bend'] for d in read)}"),
             (f"- recorded cars through such bends: {len(cars)} in "
              f"{sum(bool(d['cars']) for d in read)} files; through a tight bend of the ego's "
              f"route: {len(on_route)} in {sum(any(c['on_route'] for c in d['cars']) for d in read)}"
              " files")]
    for label, group in (("all", cars), ("on the ego's route", on_route)):
        for name in FOOTPRINTS:
            off = [c["off"][name] for c in group if c["off"][name] is not None]
            area = [c["area_off"][name] for c in group if c["area_off"][name] is not None]
            median = f", median {np.median(off):.2f} m off" if off else ""
            lines.append(f"- {label}, {name}: a corner off the road in the bend {len(off)} of "
                         f"{len(group)}{median}; the box not within the road {len(area)}"
                         + (f", median {np.median(area):.2f} m^2 outside" if area else ""))
    judged = [c for c in on_route if "checker" in c]
    for name in CHECKED if judged else ():
        meets = [c for c in judged if c["checker"][name]]
        outer = sum(c["checker_contour"][name] == "outer" for c in meets)
        lines.append(f"- on the ego's route, CommonRoad's drivability checker (its road boundary, "
                     f"lane ends open): {name} meets it in the bend: {len(meets)} of "
                     f"{len(judged)}, first at the road's outer contour in {outer} of them")
    if cars:
        out = np.array([c["orientation_out_deg"] for c in cars])
        lines.append(f"- recorded orientation out of the bend (median over each bend): median "
                     f"{np.median(out):+.1f} deg, 90% within {np.percentile(np.abs(out), 90):.1f}"
                     f" deg; the rolling body's in the same bends: median "
                     f"{np.median([c['rolling_out_deg'] for c in cars]):.1f} deg")
    if ended:
        blocked = [d for d in read if d["scenario_id"] in ended and any(
            c["on_route"] and c["off"]["ego rolling"] is not None for c in d["cars"])]
        others = [d for d in read if d["scenario_id"] in ended and d not in blocked]
        missed = [d["scenario_id"] for d in blocked if ended[d["scenario_id"]] != "goal"]
        lines.append(f"- the planner (MuJoCo, replay) without the goal: {len(missed)} of the "
                     f"{len(blocked)} files whose route has a tight bend where a rolling body "
                     f"leaves the road on a recorded car's track, "
                     f"{sum(ended[d['scenario_id']] != 'goal' for d in others)} of the "
                     f"{len(others)} others")
    return lines


def _verdicts(car: dict) -> str:
    """The checker's verdicts of a car's CHECKED footprints ('meets' / 'clear'), or ''."""
    if "checker" not in car:
        return ""
    return " / ".join("?" if car["checker"][n] is None else "meets" if car["checker"][n]
                      else "clear" for n in CHECKED)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="a folder of CommonRoad files (.xml, .xml.gz)")
    parser.add_argument("--records", help="a benchmark's records.csv: the planner's endings")
    parser.add_argument("--dc-python", help="the drivability checker venv's python: check the "
                        "route's bends with CommonRoad's road boundary too (as "
                        "benchmarks/offroad_crosscheck.py's docstring sets the venv up)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    if a.dc_python is not None and not Path(a.dc_python).is_file():
        parser.error(f"--dc-python {a.dc_python}: no such file (give the checker venv's python)")
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, scenario_files

    try:
        files = [str(p) for p in scenario_files(a.folder)]
    except ScenarioFileError as exc:
        parser.error(str(exc))
    if a.records is not None and not Path(a.records).is_file():
        parser.error(f"--records {a.records}: no such file (give a benchmark's records.csv)")
    with Pool(a.workers) as pool:
        found = pool.map(file_bends, files)
    if a.dc_python is not None:
        checked(found, a.dc_python)
    ended = endings(a.records)
    out = [f"# Recorded cars through tight bends, with a rigid car's body ({Path(a.folder).name})\n",
           ("From `benchmarks/bend_footprints.py` (its docstring says how). Off the road: the "
           "largest distance of a corner outside the drivable area in the car's bend [m]; "
           "'-': every corner on it.\n"), *summary(found, ended), "",
           "| file | planner (MuJoCo, replay) | car | on the ego's route | bend samples "
           "| median curvature [1/m] "
           "| orientation out of the bend [deg] | " + " | ".join(FOOTPRINTS)
           + " | checker: " + " / ".join(CHECKED) + " |",
           "| --- | --- | ---: | --- | ---: | ---: | ---: | " + " | ".join("---:" for _ in FOOTPRINTS)
           + " | --- |"]
    for d in found:
        if "error" in d:
            out.append(f"| {d['file']} | refused: {d['error']} | | | | | | "
                       + "| " * (len(FOOTPRINTS) + 1))
            continue
        for c in d["cars"]:
            cells = " | ".join("-" if c["off"][n] is None else f"{c['off'][n]:.2f}"
                               for n in FOOTPRINTS)
            out.append(f"| {d['scenario_id']} | {ended.get(d['scenario_id'], '')} | {c['id']} "
                       f"| {'yes' if c['on_route'] else 'no'} | {c['samples']} | {c['curvature']:.2f} | "
                       f"{c['orientation_out_deg']:+.1f} | {cells} | {_verdicts(c)} |")
    Path(a.out).write_text("\n".join(out) + "\n")
    print("\n".join(summary(found, ended)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
