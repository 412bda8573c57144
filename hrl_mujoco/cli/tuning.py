"""``hrl-mujoco tune-pid``: identify the plants in MuJoCo, design the PID gains with
python-control, validate them and write the gains file (hrl_mujoco/studies/tuning.py)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.base.files import check_writable
from hrl_mujoco.cli.common import print_json


@dataclasses.dataclass
class TunePidArgs:
    """Identify plants in MuJoCo, design PID gains with python-control, validate, write them."""

    out: str = arg("gains.json", "gains file to write; use it with --gains FILE on the "
                                 "other verbs")
    plots: str | None = arg(None, "folder for the PNG plots (identification, closed loop, "
                                  "lane change)")
    report: str | None = arg(None, "JSON report: fits, designs, margins, validation figures")
    seed: int = arg(0, "seed of the operating points (same seed, same gains)")
    vehicle: str = arg("default", "vehicle to tune for: default, ford_escort, bmw_320i, "
                                  "vw_vanagon, or a .json/.toml file")


def cmd_tune_pid(a: TunePidArgs) -> int:
    from hrl_mujoco.studies.tuning import run_tune_pid

    check_writable(a.out)
    check_writable(a.report)
    if a.plots is not None and Path(a.plots).exists() and not Path(a.plots).is_dir():
        raise UserError(f"--plots {a.plots} exists and is not a folder")
    summary, failed = run_tune_pid(a.out, a.plots, a.report, a.seed, a.vehicle)
    print_json(summary)
    if failed:
        print(f"hrl-mujoco: error: the specification is not met ({'; '.join(failed)}); best "
              f"design printed above, {a.out} left unchanged", file=sys.stderr)
        return 1
    print(f"wrote {a.out}; use it with --gains {a.out}", file=sys.stderr)
    return 0
