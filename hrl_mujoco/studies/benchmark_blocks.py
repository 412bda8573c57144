"""The scenario-set benchmark's published figures (hrl-mujoco benchmark: its summary.json per
committed run, results/commonroad/benchmark/), in README.md and docs/benchmark.md.
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, wrap

# The committed runs on the committed set (results/commonroad/benchmark/set/): pdm-planner and
# the rule on every model and traffic mode of the real part, on MuJoCo for the BSD part.
SETS = ("results/commonroad/benchmark/real_pdm_planner/summary.json",
        "results/commonroad/benchmark/real/summary.json")
BSD_SETS = ("results/commonroad/benchmark/bsd_pdm_planner/summary.json",
            "results/commonroad/benchmark/bsd/summary.json")
# CommonRoad's reactive planner on the real part: its own episodes, and its trajectories
# tracked by the PID pair (results/commonroad/reactive_planner/).
REACTIVE_PLANNER = ("results/commonroad/reactive_planner/summary.json",
                    "results/commonroad/reactive_planner/tracked/summary.json")
REACTIVE_PLANNER_RUN = "reactive planner, with the fixes"
ENDINGS = ("off_road", "loss_of_control", "timeout", "physics", "error")


def _count(count: int, files: int) -> str:
    return f"{count} ({100.0 * count / files:.1f}%)" if files else "0"


def benchmark_set(src: Sources, names: tuple[str, ...] = SETS) -> str:
    """Per run, model and traffic mode: the files, every ending (collisions with the at-fault
    ones), and the mean closed-loop planning score (eval/planner_score.py)."""
    rows, notes = [], []
    for name in names:
        summary = src.json(name)
        for key, found in summary["by_model"].items():
            files, endings = found["files"], found["endings"]
            fault = found.get("at_fault_collisions")
            collision = _count(endings.get("collision", 0), files)
            if fault is not None:
                collision += f", {fault} at fault"
            score = found.get("mean_score")
            rows.append([summary["method"], key.replace("/", ", "), str(files),
                         _count(endings.get("goal", 0), files), collision,
                         *[_count(endings.get(e, 0), files) for e in ENDINGS],
                         "-" if score is None else f"{score:.1f}"])
        notes.append(wrap(f"{summary['method']}: {summary['files']} files, "
                          f"{len(summary.get('skipped', []))} skipped (no planning problem). "
                          + made_by(src, name)))
    return (markdown_table(["method", "model, traffic", "files", "goal", "collision",
                            "off road", "loss of control", "timeout", "physics", "error",
                            "mean score"], rows)
            + "\n\n" + "\n\n".join(notes))


def benchmark_bsd(src: Sources) -> str:
    """docs/benchmark.md: the same table on the set's BSD-licensed part."""
    return benchmark_set(src, BSD_SETS)


def planner_headline(src: Sources) -> str:
    """README.md: on the real part, per planner and traffic mode on MuJoCo, the goal, the
    at-fault collisions and the mean score; beside them CommonRoad's reactive planner on its
    own kinematic model and its trajectories tracked on MuJoCo."""
    rows = []
    for name in SETS:
        summary = src.json(name)
        for traffic in ("replay", "reactive"):
            found = summary["by_model"].get(f"mujoco/{traffic}")
            if found is None:
                continue
            files = found["files"]
            rows.append([summary["method"], f"MuJoCo, {traffic}", str(files),
                         _count(found["endings"].get("goal", 0), files),
                         str(found.get("at_fault_collisions", 0)),
                         f"{found['mean_score']:.1f}"])
    own = src.json(REACTIVE_PLANNER[0])["columns"][REACTIVE_PLANNER_RUN]
    rows.append(["commonroad-reactive-planner", "its kinematic model, replay",
                 str(own["files"]), _count(own["endings"]["goal"], own["files"]),
                 str(own["at_fault"]), f"{own['mean_score']:.1f}"])
    tracked = src.json(REACTIVE_PLANNER[1])
    run = tracked["models"]["mujoco"]
    rows.append(["its trajectories tracked by the PID pair", "MuJoCo, replay",
                 str(run["files"]), _count(run["goal"], run["files"]), str(run["at_fault"]),
                 f"{run['mean_score']:.1f}"])
    left = tracked["left_out"]
    return (markdown_table(["planner", "model, traffic", "files", "goal", "at-fault collisions",
                            "mean score"], rows)
            + "\n\n" + wrap(f"The tracked trajectories leave out "
                             f"{left['no_state_past_the_start']} files where the reactive "
                             f"planner drove no state past the start and "
                             f"{left['other_time_step']} of another time step. "
                             + made_by(src, SETS[0])))


SET_SPEED = ("benchmarks/results/scenario_set_speed.json",
             "benchmarks/results/scenario_set_speed_planner.json")


def scenario_set_speed(src: Sources) -> str:
    """docs/performance.md: a set through ``benchmark`` (wall seconds from outside) and the
    busiest scene's real-time factors with replay and reactive traffic
    (benchmarks/scenario_set_speed.py)."""
    run = src.json(SET_SPEED[0])
    scene = run["scene"]
    rows = []
    for name in SET_SPEED:
        one = src.json(name)["set"]
        rows.append([f"`{one['command']}` ({one['files']} files, {one['skipped']} skipped)",
                     f"{one['wall_seconds']:.1f} s"])
    for traffic in ("replay", "reactive"):
        what = (f"{scene['file']} ({scene['obstacles']} recorded vehicles), rule episodes, "
                f"{traffic} traffic")
        rows.append([what, f"{scene[traffic]['realtime_factor']:.0f}x real time"])
    rows.append([f"{scene['file']}, bare mj_step",
                 f"{scene['raw_mj_step_realtime_factor']:.0f}x real time"])
    return (markdown_table(["what", "figure"], rows) + "\n\n"
            + "\n\n".join(made_by(src, name) for name in SET_SPEED))


BLOCKS: dict[str, BlockSpec] = {
    "benchmark-set": BlockSpec(SETS, benchmark_set),
    "benchmark-bsd": BlockSpec(BSD_SETS, benchmark_bsd),
    "planner-headline": BlockSpec(SETS + REACTIVE_PLANNER, planner_headline),
    "scenario-set-speed": BlockSpec(SET_SPEED, scenario_set_speed),
}
