"""``hrl-mujoco vehicle-check``: standard manoeuvres on our car and on CommonRoad's models,
with report.json and plots (hrl_mujoco/studies/vehicle_check.py)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.cli.common import print_json


@dataclasses.dataclass
class VehicleCheckArgs:
    """Standard manoeuvres on our car and CommonRoad's models: report.json and plots."""

    out: str | None = arg(None, "folder for report.json and the PNG plots", required=True)
    vehicle: str = arg("default", "vehicle: default, ford_escort, bmw_320i, vw_vanagon, or a "
                                  ".json/.toml file of vehicle fields")
    quick: bool = arg(False, "only the step steer at 15 m/s and the brake from 15 m/s on mu 1 "
                             "(no multi-body reference): seconds instead of minutes")
    videos: bool = arg(False, "also render a lane change at 50 km/h and a full brake on mu 0.3 "
                              "(MP4 and episode plot each; needs OpenGL)")


def cmd_vehicle_check(a: VehicleCheckArgs) -> int:
    from hrl_mujoco.sim.vehicle import load_vehicle
    from hrl_mujoco.studies.vehicle_check import run_vehicle_check

    load_vehicle(a.vehicle)  # a bad preset or file: one line, before anything is written
    out = Path(a.out)  # type: ignore[arg-type]
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    report = run_vehicle_check(a.vehicle, out, quick=a.quick,
                               progress=lambda text: print(f"vehicle-check: {text}",
                                                           file=sys.stderr))
    failed = [name for name, ok in report["checks"].items() if not ok]
    summary = {"report": str(out / "report.json"), "plots": report["plots"],
               "checks_passed": len(report["checks"]) - len(failed), "failed": failed}
    if a.videos:
        from hrl_mujoco.envs.rendering import RenderError
        from hrl_mujoco.eval.video import VideoError
        from hrl_mujoco.studies.vehicle_videos import manoeuvre_videos

        try:
            summary["videos"] = manoeuvre_videos(a.vehicle, out)
        except (RenderError, VideoError) as exc:
            raise UserError(str(exc)) from None
    print_json(summary)
    return 0
