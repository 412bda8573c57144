"""The testbed's off-road endings checked with CommonRoad's drivability checker, one rule
episode per scenario file.

commonroad-drivability-checker 2025.4.0 does not import beside the testbed's commonroad-io
2026.1 (its boundary module imports ``commonroad.geometry.shape``), so the check runs in a
venv of its own with commonroad-io 2024.3, as benchmarks/commonroad_crosscheck.py does:

    python -m venv DC_VENV
    DC_VENV/bin/pip install commonroad-drivability-checker==2025.4.0 commonroad-io==2024.3
    python benchmarks/offroad_crosscheck.py SCENARIO_FOLDER --dc-python DC_VENV/bin/python \\
        --out results/commonroad/offroad_crosscheck/real.json

One command, two stages:
1. drive (this Python, which imports hrl_mujoco): per file, the rule's episode with seed 0 in
   the default car, as ``hrl-mujoco evaluate --scenario FILE.xml`` plays it (episode 0, seed 0),
   and its samples at every control period (time, x, y, yaw of the footprint's centre) and the
   ego's half extents, into a samples file (JSON lines; not a result).
2. check (the venv's Python, ``--check SAMPLES``; imports neither hrl_mujoco nor MuJoCo): per
   file, CommonRoad's road boundary (commonroad_dc.boundary.boundary
   .create_road_boundary_obstacle with its default method, ``obb_rectangles``: oriented
   rectangles along the contours of the lanelets' union; once with the lane ends open, its
   default, once closed: BOUNDARIES) and, at each sample, the ego's footprint as the checker builds it
   (create_collision_object of a commonroad Rectangle: an oriented box) tested against the
   boundary with a collision checker. The checker's verdict: the ego leaves the road at the
   first sample whose footprint meets the boundary.

The record per file: our ending, whether it is ``off_road``, the checker's verdict per boundary
with its first time, and whether the start itself already meets the boundary;
the summary: how many off_road endings the checker confirms, how many it calls still on the
road, and the episodes the checker says left the road that did not end off_road.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

# The road boundaries checked, each a (method, settings) of create_road_boundary_obstacle:
# the checker's default (oriented rectangles along every contour of the lanelets' union, the
# ends of lanes without a successor or predecessor left open), and the same with those ends
# closed (driving past the end of the mapped road counts as leaving it, as the env's rule does).
# Its "triangulation" method needs the non-free package triangle.
BOUNDARIES = {"default": ("obb_rectangles", {}),
              "closed_lane_ends": ("obb_rectangles", {"open_lane_ends": False})}
SEED = 0  # evaluate's first episode


RULE, PLANNER = "commonroad-rule", "pdm-planner"  # the methods of --method


def fail(message: str) -> None:
    """A user's mistake: one line on stderr, exit status 2."""
    print(message, file=sys.stderr)
    raise SystemExit(2)


# ---------------------------------------------------------------- stage 1: drive (testbed)


def drive(files: list[Path], samples_path: Path, method: str) -> dict[str, Any]:
    """One episode per file of ``method`` (the rule, or the planner with the config it drives
    with, as evaluate plays them); its record and samples as one JSON line per file. A file
    the env refuses gets its one-line reason instead."""
    from hrl_mujoco.base.provenance import provenance
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.config import ScenarioConfig
    from hrl_mujoco.envs.scenarios import scenario_fields
    from hrl_mujoco.studies.commonroad_study import run_episode

    config = ScenarioConfig.from_overrides(**scenario_fields("paper"))  # evaluate's defaults
    policy = None  # the rule
    if method == PLANNER:
        from hrl_mujoco.agent.commonroad_planner import PdmPlanner, planner_config

        policy, config = PdmPlanner(), planner_config(config)
    start = time.perf_counter()
    with samples_path.open("w") as out:
        for i, path in enumerate(files):
            row: dict[str, Any] = {"scenario_file": str(path)}
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    env = CommonRoadEnv(scenario=str(path), config=config)
                    record = run_episode(env, SEED, policy)
            except Exception as exc:  # noqa: BLE001  (a file the env refuses, whatever the kind)
                message = f"{type(exc).__name__}: {exc}".splitlines()[0]
                row["error"] = message.replace(str(path), path.name)  # no machine's path
            else:
                hx, hy = env.physics.ego_half_extents
                t, x, y, yaw, _ = (list(v) for v in zip(*env.trajectory, strict=True))
                row.update(scenario_id=record["scenario_id"], termination=record["termination"],
                           time_s=record["time_s"], start_speed=record["start_speed"],
                           half_length=float(hx), half_width=float(hy),
                           t=t, x=x, y=y, yaw=yaw)
                env.close()
            out.write(json.dumps(row) + "\n")
            print(f"drive {i + 1}/{len(files)} {path.name}: "
                  f"{row.get('termination', row.get('error'))}", file=sys.stderr, flush=True)
    made = provenance()
    made["wall_seconds"] = round(time.perf_counter() - start, 1)
    return made


# ---------------------------------------------------------------- stage 2: check (venv)


def road_boundaries(scenario_path: str) -> tuple[dict[str, Any], Any]:
    """CommonRoad's road boundaries (BOUNDARIES) of the file's lanelet network, each as a
    collision checker holding it, and the plain union of its lanelet polygons (shapely, each
    polygon made valid first: some files' self-intersect), or the one-line reason it fails."""
    import shapely
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad_dc import pycrcc
    from commonroad_dc.boundary.boundary import create_road_boundary_obstacle

    scenario, _ = CommonRoadFileReader(scenario_path).open()
    checkers = {}
    for name, (method, settings) in BOUNDARIES.items():
        _, shape_group = create_road_boundary_obstacle(scenario, method=method, **settings)
        checker = pycrcc.CollisionChecker()
        checker.add_collision_object(shape_group)
        checkers[name] = checker
    try:
        union = shapely.union_all([shapely.make_valid(lanelet.polygon.shapely_object)
                                   for lanelet in scenario.lanelet_network.lanelets])
    except shapely.errors.GEOSException as exc:
        union = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return checkers, union


def contact_contour(union: Any, row: dict[str, Any], i: int) -> str:
    """Which contour of ``union``, the plain union of the lanelet polygons (shapely; the checker
    unions them with GPC), the footprint at sample ``i`` meets: ``outer`` (the road's edge or
    end), ``inner`` only (a hole or sliver inside the road), ``neither`` (the two unions differ
    there), or ``unknown`` where shapely could not union them."""
    import shapely

    if isinstance(union, str):
        return "unknown"
    c, s = math.cos(row["yaw"][i]), math.sin(row["yaw"][i])
    hx, hy = row["half_length"], row["half_width"]
    corners = [(row["x"][i] + c * a - s * b, row["y"][i] + s * a + c * b)
               for a, b in ((hx, hy), (hx, -hy), (-hx, -hy), (-hx, hy))]
    footprint = shapely.Polygon(corners)
    parts = [g for g in getattr(union, "geoms", [union]) if isinstance(g, shapely.Polygon)]
    if any(footprint.intersects(part.exterior) for part in parts):
        return "outer"
    if any(footprint.intersects(ring) for part in parts for ring in part.interiors):
        return "inner"
    return "neither"


def first_contact(checker, row: dict[str, Any]) -> int | None:
    """The first sample whose footprint (a commonroad Rectangle made a collision object by the
    checker's dispatch) meets the boundary held by ``checker``; None when none does."""
    import numpy as np
    from commonroad.geometry.shape import Rectangle
    from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
        create_collision_object,
    )

    length, width = 2.0 * row["half_length"], 2.0 * row["half_width"]
    for i, (x, y, yaw) in enumerate(zip(row["x"], row["y"], row["yaw"], strict=True)):
        box = create_collision_object(Rectangle(length, width, np.array([x, y]), yaw))
        if checker.collide(box):
            return i
    return None


def check_row(row: dict[str, Any]) -> dict[str, Any]:
    """One file's record: our ending beside the checker's verdict per boundary."""
    out = {k: row.get(k) for k in ("scenario_id", "termination", "time_s", "start_speed",
                                   "error")}
    out = {"scenario_file": Path(row["scenario_file"]).name, **out}
    if row.get("error") is not None:
        return out
    out["off_road_ending"] = row["termination"] == "off_road"
    out["footprint_m"] = [2.0 * row["half_length"], 2.0 * row["half_width"]]
    out["samples"] = len(row["t"])
    t0 = time.perf_counter()
    try:
        checkers, union = road_boundaries(row["scenario_file"])
    except Exception as exc:  # noqa: BLE001  (the boundary's construction raises several kinds)
        out["checker_error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
        return out
    for name, checker in checkers.items():
        i = first_contact(checker, row)
        out[name] = {"leaves_road": i is not None,
                     "first_time_s": None if i is None else row["t"][i],
                     "at_start": i == 0,
                     "contour": None if i is None else contact_contour(union, row, i)}
    if out["off_road_ending"]:  # the contour our ending's footprint meets
        out["ending_contour"] = contact_contour(union, row, len(row["t"]) - 1)
    if isinstance(union, str):
        out["union_error"] = union
    out["check_seconds"] = round(time.perf_counter() - t0, 3)
    return out


def agreement(rows: list[dict[str, Any]], boundary: str) -> dict[str, Any]:
    """Our endings against the checker's verdict with one of BOUNDARIES."""
    checked = [r for r in rows if boundary in r]
    ours = [r for r in checked if r["off_road_ending"]]
    others = [r for r in checked if not r["off_road_ending"]]
    confirmed = [r for r in ours if r[boundary]["leaves_road"]]
    missed = [r for r in others if r[boundary]["leaves_road"]]
    return {"episodes_checked": len(checked),
            "off_road_endings": len(ours),
            "off_road_confirmed": len(confirmed),
            "off_road_still_on_road": len(ours) - len(confirmed),
            "other_endings": len(others),
            "other_endings_leaving_road": len(missed),
            "other_endings_leaving_road_at_start": sum(r[boundary]["at_start"] for r in missed),
            "agree": len(confirmed) + len(others) - len(missed),
            "still_on_road_files": [r["scenario_id"] for r in ours if not r[boundary]["leaves_road"]],
            "leaving_road_files": {r["scenario_id"]: r["termination"] for r in missed}}


def check(samples_path: Path) -> dict[str, Any]:
    """Stage 2 over a samples file: the per-file records, the agreement per boundary, and the
    venv's library versions."""
    import platform
    from importlib import metadata

    try:
        from commonroad_dc.boundary import boundary  # noqa: F401
    except Exception as exc:  # noqa: BLE001  (missing, or built for another commonroad-io)
        fail(f"offroad_crosscheck --check: commonroad_dc's boundary module does not import here "
             f"({type(exc).__name__}: {exc}); run it with the drivability checker venv's python")
    logging.disable(logging.WARNING)
    warnings.simplefilter("ignore")
    start = time.perf_counter()
    rows = []
    with samples_path.open() as lines:
        for line in lines:
            rows.append(check_row(json.loads(line)))
            r = rows[-1]
            verdict = {m: r[m]["leaves_road"] for m in BOUNDARIES if m in r}
            print(f"check {len(rows)} {Path(r['scenario_file']).name}: ours "
                  f"{r.get('termination')} checker {verdict or r.get('checker_error')}",
                  file=sys.stderr, flush=True)
    libraries = {}
    for name in ("commonroad-io", "commonroad-drivability-checker", "numpy", "shapely"):
        try:
            libraries[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            libraries[name] = None
    libraries["python"] = platform.python_version()
    return {"boundaries": {k: {"method": m, **kw} for k, (m, kw) in BOUNDARIES.items()},
            "agreement": {m: agreement(rows, m) for m in BOUNDARIES},
            "refused_by_env": sum(r.get("error") is not None for r in rows),
            "checker_errors": sum(r.get("checker_error") is not None for r in rows),
            "per_file": rows,
            "check_provenance": {"libraries": libraries, "machine": platform.platform(),
                                 "wall_seconds": round(time.perf_counter() - start, 1)}}


# ---------------------------------------------------------------- the command


def scenario_paths(inputs: list[str]) -> list[Path]:
    """The .xml files named, and those in the folders named, sorted by name."""
    files: list[Path] = []
    for name in inputs:
        p = Path(name)
        if p.is_dir():
            files.extend(sorted(p.glob("*.xml")))
        elif p.suffix == ".xml" and p.is_file():
            files.append(p)
        else:
            fail(f"offroad_crosscheck: {name}: not a scenario file (.xml) or a folder of them")
    if not files:
        fail("offroad_crosscheck: no scenario files (.xml) in " + ", ".join(inputs))
    return files


def recorded_path(argument: str) -> str:
    """An argument as the record keeps it: a path outside the working directory by its last
    part after "…/" (a result records no path of the machine that made it)."""
    path = Path(argument)
    if not path.is_absolute():
        return argument
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return f"…/{path.name}"


def summary_lines(result: dict[str, Any]) -> list[str]:
    lines = []
    for boundary, a in result["agreement"].items():
        lines.append(
            f"{boundary}: {a['episodes_checked']} episodes checked; off_road endings "
            f"{a['off_road_endings']}: checker confirms {a['off_road_confirmed']}, still on the "
            f"road {a['off_road_still_on_road']}; other endings {a['other_endings']}: checker "
            f"says left the road {a['other_endings_leaving_road']} (at the start "
            f"{a['other_endings_leaving_road_at_start']}); agree {a['agree']}")
    lines.append(f"refused by the env {result['refused_by_env']}, checker errors "
                 f"{result['checker_errors']}")
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenarios", nargs="*", help="scenario files (.xml) or folders of them")
    p.add_argument("--dc-python", help="the drivability checker venv's python (stage 2)")
    p.add_argument("--out", help="the records as JSON")
    p.add_argument("--samples", help="the samples file (default: a temporary one)")
    p.add_argument("--method", choices=(RULE, PLANNER), default=RULE,
                   help="whose episodes are driven (default: the rule)")
    p.add_argument("--check", metavar="SAMPLES",
                   help="stage 2 alone, on a samples file (run by the venv's python)")
    a = p.parse_args(argv)
    if a.check:
        result = check(Path(a.check))
        Path(a.out).write_text(json.dumps(result, indent=1) + "\n")
        return 0
    if not a.dc_python or not a.out:
        p.error("give --dc-python (the drivability checker's venv) and --out")
    files = scenario_paths(a.scenarios)
    samples = Path(a.samples or tempfile.mkstemp(suffix=".jsonl", prefix="offroad_")[1])
    made = drive(files, samples, a.method)
    checked = Path(tempfile.mkstemp(suffix=".json", prefix="offroad_check_")[1])
    subprocess.run([a.dc_python, __file__, "--check", str(samples), "--out", str(checked)],
                   check=True)
    result = json.loads(checked.read_text())
    checked.unlink()
    argv_list = sys.argv[1:] if argv is None else argv
    made["command"] = " ".join(["python", "benchmarks/offroad_crosscheck.py",
                                *map(recorded_path, argv_list)])
    result["provenance"] = made
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(result, indent=1, allow_nan=False) + "\n")
    for line in summary_lines(result):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
