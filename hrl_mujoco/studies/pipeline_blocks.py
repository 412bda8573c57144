"""The main job's published text (hrl_mujoco/studies/pipeline.py's results/pipeline): what
``hrl-mujoco pipeline`` printed at its end and the line ``evaluate`` prints, in README.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hrl_mujoco.studies.blocks import BlockSpec, Sources, wrap

PIPELINE = "results/pipeline/summary.json"
PIPELINE_RULE = "results/pipeline/eval_slot_pid.json"


def pipeline_closing(src: Sources) -> str:
    """README: what ``hrl-mujoco pipeline`` printed at its end, as an indented code block, then
    how long it took and on what."""
    from hrl_mujoco.studies.pipeline import pipeline_report

    summary = src.json(PIPELINE)
    out = Path(summary["files"]["summary"]).parent.as_posix()
    printed = "\n".join("    " + line for line in pipeline_report(summary, out).split("\n"))
    return printed + "\n\n" + _pipeline_time(summary)


def _pipeline_time(summary: dict[str, Any]) -> str:
    record = summary["provenance"]
    machine = record["machine"]
    arch = next((a for a in ("x86_64", "aarch64", "arm64", "AMD64") if a in machine["platform"]),
                machine["platform"])
    return wrap(f"({summary['wall_seconds']:.0f} s, {record['cpu_seconds']:.0f} s of them CPU "
                f"time, on a {machine['cpu_count']}-core {arch} machine ({machine['simd']}) "
                f"with a 1-minute load of {machine['load_average_1min']['start']:g} at the "
                f"start; `{PIPELINE}`.) Run again into the same folder, it reuses the trained "
                "agent and says so.")


def evaluate_example(src: Sources) -> str:
    """README: the line ``hrl-mujoco evaluate --episodes 200`` prints, from the slot rule's
    evaluation in the main job (the same policy, seeds and scenario)."""
    from hrl_mujoco.studies.summaries import evaluate_line, summary_line

    return "    " + evaluate_line(summary_line(src.json(PIPELINE_RULE)))


BLOCKS: dict[str, BlockSpec] = {
    "pipeline-closing": BlockSpec((PIPELINE,), pipeline_closing),
    "evaluate-example": BlockSpec((PIPELINE_RULE,), evaluate_example),
}
