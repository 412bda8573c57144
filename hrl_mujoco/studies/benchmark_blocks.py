"""The scenario-set benchmark's published figures (hrl-mujoco benchmark: its summary.json per
committed run, results/commonroad/benchmark/), in README.md and docs/benchmark.md.
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, wrap

# The committed runs on the real set: the rule (every model and traffic mode) and pdm-planner.
SETS = ("results/commonroad/benchmark/real/summary.json",
        "results/commonroad/benchmark/real_pdm_planner/summary.json")
ENDINGS = ("off_road", "loss_of_control", "timeout", "physics", "error")


def _count(count: int, files: int) -> str:
    return f"{count} ({100.0 * count / files:.1f}%)" if files else "0"


def benchmark_set(src: Sources) -> str:
    """Per run, model and traffic mode: the files, every ending (collisions with the at-fault
    ones), and the mean closed-loop planning score (eval/planner_score.py)."""
    rows, notes = [], []
    for name in SETS:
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


SET_SPEED = ("benchmarks/results/scenario_set_speed.json",)


def scenario_set_speed(src: Sources) -> str:
    """docs/performance.md: a set through ``benchmark`` (wall seconds from outside) and the
    busiest scene's real-time factors with replay and reactive traffic
    (benchmarks/scenario_set_speed.py)."""
    run = src.json(SET_SPEED[0])
    one, scene = run["set"], run["scene"]
    rows = [[f"`{one['command']}` ({one['files']} files, {one['skipped']} skipped)",
             f"{one['wall_seconds']:.1f} s"]]
    for traffic in ("replay", "reactive"):
        what = (f"{scene['file']} ({scene['obstacles']} recorded vehicles), rule episodes, "
                f"{traffic} traffic")
        rows.append([what, f"{scene[traffic]['realtime_factor']:.0f}x real time"])
    rows.append([f"{scene['file']}, bare mj_step",
                 f"{scene['raw_mj_step_realtime_factor']:.0f}x real time"])
    return markdown_table(["what", "figure"], rows) + "\n\n" + made_by(src, SET_SPEED[0])


BLOCKS: dict[str, BlockSpec] = {
    "benchmark-set": BlockSpec(SETS, benchmark_set),
    "scenario-set-speed": BlockSpec(SET_SPEED, scenario_set_speed),
}
