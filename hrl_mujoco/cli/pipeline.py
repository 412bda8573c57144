"""``hrl-mujoco pipeline``: the main job on one scenario, gains, training, evaluation and a
video in one folder (hrl_mujoco/studies/pipeline.py)."""

from __future__ import annotations

import dataclasses
import sys
from typing import Literal

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.cli.arguments import ScenarioArgs
from hrl_mujoco.cli.common import check_positive, scenario_config
from hrl_mujoco.studies.pipeline import pipeline_report


@dataclasses.dataclass
class PipelineArgs(ScenarioArgs):
    """The main job on the default scenario: gains, train, evaluate, render, in one folder."""

    out: str = arg("runs/default", "folder for everything the job writes")
    method: Literal["hddqn-pid-lstm", "hddqn-pid", "ddqn-pid", "hddqn"] = arg(
        "hddqn-pid-lstm", "method to train (the paper's)")
    episodes: int = arg(600, "training episodes (a few minutes here; the paper used 2000)")
    eval_episodes: int = arg(200, "evaluation episodes, for the agent and for slot-pid")
    seed: int = arg(0, "training seed")
    tune: bool = arg(False, "re-tune the PID gains into DIR/gains.json first (else the "
                            "committed gains)")
    camera: Literal["chase", "top"] = arg("chase", "video camera")
    quiet: bool = arg(False, "no progress bars")


def cmd_pipeline(a: PipelineArgs) -> int:
    from hrl_mujoco.studies.pipeline import run_pipeline

    for name in ("episodes", "eval_episodes"):
        check_positive(name, getattr(a, name))
    if a.tune and a.gains:
        raise UserError("--tune writes its own gains: leave out --gains")
    def say(text: str) -> None:
        print(f"pipeline: {text}", file=sys.stderr)

    say(f"{a.method}, {a.episodes} training episodes (seed {a.seed}), then {a.eval_episodes} "
        f"evaluation episodes each of the agent and the slot rule, then a video, in {a.out}")
    summary = run_pipeline(a.out, a.method, a.episodes, a.eval_episodes, a.seed, a.tune,
                           a.camera, a.quiet, scenario_config(a), say=say)
    print(pipeline_report(summary, a.out))
    return 0
