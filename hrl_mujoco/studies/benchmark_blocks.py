"""The scenario-set benchmark's published figures (hrl-mujoco benchmark: its summary.json per
committed set, results/commonroad/benchmark/), in README.md and docs/benchmark.md.
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by

SETS = ("results/commonroad/benchmark/real/summary.json",)
ENDINGS = ("goal", "collision", "off_road", "loss_of_control", "timeout", "physics", "error")


def _percent(count: int, files: int) -> str:
    return f"{count} ({100.0 * count / files:.1f}%)" if files else "0"


def benchmark_set(src: Sources) -> str:
    """Per model and traffic mode: the files, every ending (collisions with the at-fault
    ones), and the set's mean planning score (eval/planner_score.py)."""
    blocks = []
    for name in SETS:
        summary = src.json(name)
        rows = []
        for key, found in summary["by_model"].items():
            files, endings = found["files"], found["endings"]
            fault = found.get("at_fault_collisions")
            collision = _percent(endings.get("collision", 0), files)
            if fault is not None:
                collision += f", {fault} at fault"
            score = found.get("mean_score")
            rows.append([key.replace("/", ", "), str(files),
                         _percent(endings.get("goal", 0), files), collision,
                         *[_percent(endings.get(e, 0), files) for e in ENDINGS[2:]],
                         "-" if score is None else f"{score:.1f}"])
        skipped = len(summary.get("skipped", []))
        blocks.append(markdown_table(
            ["model, traffic", "files", "goal", "collision", "off road", "loss of control",
             "timeout", "physics", "error", "mean score"], rows)
            + f"\n\n{summary['files']} files, {skipped} skipped (no planning problem or "
              f"unreadable); method {summary['method']}. " + made_by(src, name))
    return "\n\n".join(blocks)


BLOCKS: dict[str, BlockSpec] = {
    "benchmark-set": BlockSpec(SETS, benchmark_set),
}
