"""``hrl-mujoco scenario-study``: the fidelity ladder on a folder of CommonRoad scenario files
(hrl_mujoco/studies/commonroad_ladder.py)."""

from __future__ import annotations

import dataclasses
import shlex
import sys
from pathlib import Path
from typing import Literal

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.envs.config import ScenarioConfig


@dataclasses.dataclass
class ScenarioStudyArgs:
    """CommonRoad scenario files on MuJoCo, ST and KS: table (md, csv, json) and videos."""

    scenario: str = arg("mjcf_scenes/commonroad", "a folder of CommonRoad .xml files, a file, "
                                                  "or a comma-separated list")
    out: str | None = arg(None, "results folder: table.md, table.csv, results.json, videos/",
                          required=True)
    dynamics: str = arg("mujoco,single_track,kinematic", "comma-separated vehicle models")
    checkpoint: list[str] | None = arg(None, "a trained run folder whose agent takes "
                                             "CommonRoad-v0's observation (repeatable), run "
                                             "beside the rule")
    episodes: int = arg(1, "episodes per file, method and model (episode k: seed + k)")
    seed: int = arg(0, "seed of the first episode")
    vehicle: str = arg("default", "vehicle: default, ford_escort, bmw_320i, vw_vanagon, or a "
                                  ".json/.toml file of vehicle fields")
    set: list[str] | None = arg(None, "FIELD=VALUE (repeatable): a scenario field, e.g. "
                                      "tyre_friction=0.7")
    no_videos: bool = arg(False, "leave out the videos")
    camera: Literal["chase", "top"] = arg("chase", "the videos' camera, following the ego")
    width: int = arg(480, "video frame width in pixels")
    height: int = arg(360, "video frame height in pixels")
    replay_file: str | None = arg(None, "the file of the replay check (default: the first "
                                        "file with US101 in its name)")
    quiet: bool = arg(False, "no progress lines")


def command_line(a: ScenarioStudyArgs) -> str:
    """The command these arguments are: the flags apart from their defaults."""
    parts = ["hrl-mujoco", "scenario-study"]
    for f in dataclasses.fields(a):
        value = getattr(a, f.name)
        if value == f.default:
            continue
        flag = "--" + f.name.replace("_", "-")
        if isinstance(value, bool):
            parts.append(flag)
        elif isinstance(value, list):
            for item in value:
                parts += [flag, str(item)]
        else:
            parts += [flag, str(value)]
    return shlex.join(parts)


def cmd_scenario_study(a: ScenarioStudyArgs) -> int:
    from hrl_mujoco.base.files import json_text
    from hrl_mujoco.cli.scenario_files import scenario_paths
    from hrl_mujoco.envs.scenarios import parse_set
    from hrl_mujoco.studies.commonroad_ladder import MODELS, ladder_study

    out = Path(a.out)  # type: ignore[arg-type]
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    if a.episodes <= 0:
        raise UserError(f"--episodes must be > 0, got {a.episodes}")
    models = tuple(m.strip() for m in a.dynamics.split(","))
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise UserError(f"--dynamics: unknown model '{unknown[0]}' (choose from "
                        f"{', '.join(MODELS)})")
    fields = parse_set(a.set or [])
    if a.vehicle != "default":
        fields["vehicle"] = a.vehicle
    if "dynamics" in fields:
        raise UserError("--set dynamics: give the models with --dynamics")
    config = ScenarioConfig.from_overrides(**fields)
    if not a.no_videos:
        from hrl_mujoco.envs.rendering import RenderError, select_backend
        from hrl_mujoco.eval.video import VideoError, find_ffmpeg

        try:
            select_backend()
            find_ffmpeg()
        except (RenderError, VideoError) as exc:
            raise UserError(str(exc)) from None
    result = ladder_study(
        scenario_paths(a.scenario), out, models=models, episodes=a.episodes, seed=a.seed,
        config=config, checkpoints=tuple(a.checkpoint or ()), videos=not a.no_videos,
        camera=a.camera, width=a.width, height=a.height, replay_file=a.replay_file,
        command=command_line(a),
        progress=None if a.quiet else lambda text: print(text, file=sys.stderr))
    print(json_text({"table": str(out / "table.md"), "csv": str(out / "table.csv"),
                     "json": str(out / "results.json"),
                     "videos": [str(out / "videos" / v["video"])
                                for v in result["videos"]["files"]],
                     "rows": len(result["rows"]),
                     "wall_seconds": round(result["wall_seconds"], 1)}), end="")
    return 0
