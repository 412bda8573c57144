"""CommonRoad scenario files' published figures: the speed of the two trees
(benchmarks/README.md), ``bench --scenario`` per vehicle model (results/commonroad/bench), and
the cross-check against the drivability checker and commonroad-crime
(results/commonroad/crosscheck), in docs/commonroad.md.
"""

from __future__ import annotations

import statistics
from pathlib import Path

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import MODELS, BlockSpec, Sources, made_by, meets, wrap

COMMONROAD_SPEED = "benchmarks/commonroad_speed.json"


def commonroad_speed(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/commonroad_speed.py's two trees per scenario file,
    medians over the rounds (ranges in brackets)."""
    runs = src.json(COMMONROAD_SPEED)["runs"]

    def ranged(values: list[float], decimals: int, suffix: str = "") -> str:
        return (f"{statistics.median(values):.{decimals}f}{suffix} ({min(values):.{decimals}f}-"
                f"{max(values):.{decimals}f})")

    rows = []
    for name in dict.fromkeys(r["file"] for r in runs):
        for version in ("old", "new"):
            mine = [r for r in runs if r["file"] == name and r["version"] == version]
            rows.append([
                f"{Path(name).stem} ({mine[0]['obstacles']}), {version}",
                f"{statistics.median(r['realtime_factor'] for r in mine):.1f}x",
                ranged([r["cpu_realtime_factor"] for r in mine], 1, "x"),
                ranged([r["raw_mj_step_cpu_realtime_factor"] for r in mine], 1, "x"),
                ranged([r["read_seconds"] + r["scene_seconds"] for r in mine], 2),
                (f"{statistics.median(r['read_seconds'] for r in mine):.2f}, "
                 f"{statistics.median(r['scene_seconds'] for r in mine):.2f}")])
    record = src.json(COMMONROAD_SPEED)
    made = (made_by(src, COMMONROAD_SPEED) if record.get("provenance") else wrap(
        f"`{COMMONROAD_SPEED}`: made by `{record['command']}`; the file records no code "
        "version, machine or load."))
    return (markdown_table(["file (recorded vehicles), version", "env, wall", "env, CPU",
                            "bare mj_step, CPU", "read + scene [s]", "read, scene [s]"], rows)
            + "\n\n" + made)


COMMONROAD_BENCH = tuple(f"results/commonroad/bench/{m}.json" for m in MODELS)
COMMONROAD_TARGET = 100.0  # x real time with the rule, the file with the most recorded vehicles


def commonroad_models(src: Sources) -> str:
    """docs/commonroad.md: `bench --scenario` on the scenario set for each vehicle model: per
    file the read and scene-build times (MuJoCo's run) and, per model, the env with the rule
    against the bare model."""
    runs = {m: {f["scenario_id"]: f for f in src.json(name)["scenarios"]}
            for m, name in zip(MODELS, COMMONROAD_BENCH)}
    rows = []
    for sid, f in runs["mujoco"].items():
        rows.append([sid, str(f["obstacles"]), f"{f['read_seconds']:.2f}",
                     f"{f['build_seconds']:.2f}"]
                    + [f"{runs[m][sid]['realtime_factor']:.1f} / "
                       f"{runs[m][sid]['raw_step_realtime_factor']:.0f}" for m in MODELS])
    busiest = max(runs["mujoco"].values(), key=lambda f: f["obstacles"])
    target = (f"Target: at least {COMMONROAD_TARGET:g}x real time on MuJoCo with the rule on the "
              f"file with the most recorded vehicles ({busiest['scenario_id']}, "
              f"{busiest['obstacles']}): {busiest['realtime_factor']:.1f}x, "
              f"{meets(busiest['realtime_factor'], COMMONROAD_TARGET)}; reading plus building "
              f"under 2 s on every file: "
              + meets(max(f["read_seconds"] + f["build_seconds"]
                           for f in runs["mujoco"].values()), 2.0, at_least=False) + ".")
    return (markdown_table(["file", "recorded vehicles", "read [s]", "MuJoCo scene [s]",
                            "MuJoCo: env / bare", "ST: env / bare", "KS: env / bare"], rows)
            + "\n\n" + wrap(target) + "\n\n"
            + "\n".join(made_by(src, name) for name in COMMONROAD_BENCH))


CROSSCHECK = "results/commonroad/crosscheck/check.json"


def _crosscheck_made_by(src: Sources) -> str:
    record = src.json(CROSSCHECK)["provenance"]
    libs = record["libraries"]
    return wrap(f"`{CROSSCHECK}`: made by benchmarks/commonroad_crosscheck.py in a venv with "
                f"commonroad-io {libs['commonroad-io']}, commonroad-drivability-checker "
                f"{libs['commonroad-drivability-checker']} and commonroad-crime "
                f"{libs['commonroad-crime']} (Python {libs['python']}), on the solution "
                f"files of {len(record['evaluate'])} `evaluate` runs beside it (their "
                f"commands in its provenance record), in {record['wall_seconds']:.0f} s.")


def commonroad_feasibility(src: Sources) -> str:
    """docs/commonroad.md: the drivability checker's KS and ST feasibility of each file's
    driven trajectory, and where the first infeasible transition is."""
    episodes = src.json(CROSSCHECK)["per_episode"]
    rows = []
    for e in episodes:
        f = e["feasible"]
        first = []
        for model in ("KS", "ST"):
            where = f.get(f"{model}_first_infeasible")
            if where:
                first.append(f"{model}: step {where['time_step']}, steering rate "
                             f"{where['steering_angle_speed']:.2g} rad/s, "
                             f"{100 * where['position_error_m']:.1f} cm off")
        rate = (f"{abs(e['max_steering_rate_rad_s']):.2f} ({e['max_steering_rate_step']})"
                if e["max_steering_rate_rad_s"] is not None else "-")
        rows.append([e["scenario_id"], str(e["states"]), rate]
                    + ["yes" if f[m] else "no" for m in ("KS", "ST")] + ["; ".join(first)])
    shares = ", ".join(f"{m} {sum(e['feasible'][m] for e in episodes)} of {len(episodes)}"
                       for m in ("KS", "ST"))
    return (markdown_table(["file", "states", "largest steering rate [rad/s] (step)",
                            "KS feasible", "ST feasible", "first infeasible transition"], rows)
            + f"\n\nFeasible over the {len(episodes)} files: {shares}.\n\n"
            + _crosscheck_made_by(src))


def commonroad_crime(src: Sources) -> str:
    """docs/commonroad.md: evaluate's TTC and THW against the same definitions on crime's
    reference path and against commonroad-crime's own measures."""
    def s(value: float | None, decimals: int) -> str:
        return "-" if value is None else f"{value:.{decimals}f}"

    rows = [[e["scenario_id"], s(e["min_ttc_s"], 3), s(e["crime_path_min_ttc_s"], 3),
             s(e["crime_min_ttc_s"], 2), s(e["min_thw_s"], 3), s(e["crime_path_min_thw_s"], 3),
             s(e["crime_min_thw_s"], 2), s(e["crime_min_hw_m"], 2)]
            for e in src.json(CROSSCHECK)["per_episode"]]
    return markdown_table(["file", "TTC ours", "TTC path", "TTC crime", "THW ours", "THW path",
                           "THW crime", "HW crime [m]"], rows)


BLOCKS: dict[str, BlockSpec] = {
    "commonroad-speed": BlockSpec((COMMONROAD_SPEED,), commonroad_speed),
    "commonroad-models": BlockSpec(COMMONROAD_BENCH, commonroad_models),
    "commonroad-feasibility": BlockSpec((CROSSCHECK,), commonroad_feasibility),
    "commonroad-crime": BlockSpec((CROSSCHECK,), commonroad_crime),
}
