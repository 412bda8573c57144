"""``hrl-mujoco evaluate`` and ``hrl-mujoco render``: a policy's seeded episodes, scored or
filmed (on the lane change, or on CommonRoad scenario files with ``--scenario FILE.xml``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Literal

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.base.files import check_writable, write_json
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.cli.arguments import NoiseArgs, ScenarioArgs
from hrl_mujoco.cli.common import check_positive, print_json, scenario_config
from hrl_mujoco.cli.scenario_files import file_config, is_scenario_file, scenario_paths
from hrl_mujoco.cli.scenario_split import SplitArgs, split_scenario
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.summaries import evaluate_line, scenario_summary_line, summary_line

PLANNER = "pdm-planner"  # hrl_mujoco/agent/commonroad_planner.py's METHOD, the files' default
RULE = "commonroad-rule"  # hrl_mujoco/agent/commonroad_rule.py, by name
LANE_CHANGE_METHODS = ("slot-pid", "slot-direct", "slot-mpc")  # the first is the default
FILE_METHODS = (PLANNER, RULE)
METHOD_HELP = ("rule policy (without --checkpoint): on the lane change slot-pid (default), "
               "slot-direct or slot-mpc; on --scenario files pdm-planner (default, "
               "docs/planner.md) or commonroad-rule")


@dataclasses.dataclass
class EvaluateArgs(ScenarioArgs, NoiseArgs, SplitArgs):
    """Evaluate a policy over seeded episodes and print the Table I metrics."""

    method: str | None = arg(None, METHOD_HELP)
    checkpoint: str | None = arg(None, "a trained run folder (hrl-mujoco train --out DIR)")
    safety_layer: bool = arg(False, "with --scenario and --checkpoint of a run trained with "
                                    "--actions proposals: drive the first of its ranked actions "
                                    "the planner's forecast finds safe (agent/safety_layer.py)")
    policy: str | None = arg(None, "an outside policy: module:callable (observation -> action, "
                                   "or an object with predict) or sb3:PATH.zip (Stable-Baselines3)")
    episodes: int = arg(200, "number of evaluation episodes")
    seed: int = arg(0, "seed of the first episode (episode k uses seed + k)")
    json: str | None = arg(None, "the full metrics as JSON: to this file, or alone (--json) "
                                 "on stdout instead of the summary line", const="-")
    quiet: bool = arg(False, "no progress bar")
    solutions: str | None = arg(None, "with --scenario FILE.xml: a folder for each episode's "
                                      "driven trajectory as a CommonRoad solution file")
    num_envs: int = arg(1, "episodes played at once, each worker process with its own env "
                           "(the same metrics as one env)")
    strict: bool = arg(False, "with --scenario FOLDER or a list: stop at the first file that "
                              "cannot be used (exit 2) instead of skipping it")


@dataclasses.dataclass
class RenderArgs(ScenarioArgs, NoiseArgs):
    """Render rollout videos headless (MP4) with an episode plot (PNG) beside each."""

    out: str | None = arg(None, "output video, FILE.mp4", required=True)
    method: str | None = arg(None, METHOD_HELP)
    checkpoint: str | None = arg(None, "a trained run folder (hrl-mujoco train --out DIR)")
    safety_layer: bool = arg(False, "with --scenario and --checkpoint of a run trained with "
                                    "--actions proposals: drive the first of its ranked actions "
                                    "the planner's forecast finds safe (agent/safety_layer.py)")
    policy: str | None = arg(None, "an outside policy: module:callable (observation -> action, "
                                   "or an object with predict) or sb3:PATH.zip (Stable-Baselines3)")
    camera: Literal["chase", "top"] = arg("chase", "camera: chase (behind the ego) or top")
    seed: int = arg(0, "seed of the first episode (episode k uses seed + k)")
    episodes: int = arg(1, "episodes, one after the other in the video")
    width: int = arg(640, "frame width in pixels")
    height: int = arg(480, "frame height in pixels")
    compare: str | None = arg(None, "comma-separated policies (rule methods or run folders) "
                                    "rendered side by side on the same seed")
    json: str | None = arg(None, "the summary (frames, plots, each episode's figures) as "
                                 "JSON: to this file, or alone (--json) on stdout", const="-")
    quiet: bool = arg(False, "no progress bar")


def _json_file(path: str | None) -> str | None:
    """A --json value naming a file (None: the flag alone, stdout, or no flag)."""
    return None if path in (None, "-") else path


def method_of(a: Any) -> str:
    """The --method asked for, or its default for the task (scenario files or the lane
    change); an unknown one or one of the other task's: UserError."""
    files = is_scenario_file(a.scenario)
    allowed = FILE_METHODS if files else LANE_CHANGE_METHODS
    if a.method is None:
        return allowed[0]
    if a.method not in allowed:
        where = "--scenario files" if files else "the lane change (no --scenario FILE.xml)"
        raise UserError(f"--method {a.method}: on {where} give one of {', '.join(allowed)}")
    return a.method


def _check_safety_layer(a: Any) -> None:
    if a.safety_layer and not (a.checkpoint and is_scenario_file(a.scenario)):
        raise UserError("--safety-layer needs --scenario and --checkpoint RUN (a run trained "
                        "with --actions proposals): give both or leave it out")


def _scenario_policy(a: Any) -> tuple[str, Any, ScenarioConfig]:
    """On scenario files: the planner (the default), the CommonRoad rule (policy None), or the
    greedy policy of the run in --checkpoint (trained on scenario files), with the scenario
    fields it runs with."""
    if not a.checkpoint and method_of(a) == PLANNER:
        from hrl_mujoco.agent.commonroad_planner import PdmPlanner, planner_config

        return PLANNER, PdmPlanner(), planner_config(file_config(a))
    if not a.checkpoint:
        return RULE, None, file_config(a)
    from hrl_mujoco.agent.policies import load_policy
    from hrl_mujoco.agent.scenario_training import check_checkpoint_observation

    label, policy, config = load_policy(a.checkpoint, file_config(a), scenario_files=True,
                                        safety_layer=a.safety_layer)
    check_checkpoint_observation(a.checkpoint, policy.obs_size)
    return label, policy, config


def cmd_evaluate(a: EvaluateArgs) -> int:
    from hrl_mujoco.studies.evaluation import evaluate_policy

    check_positive("episodes", a.episodes)
    check_positive("num_envs", a.num_envs)
    check_writable(_json_file(a.json))
    paths, split = split_scenario(a)  # UserError for --split without a folder
    _check_safety_layer(a)
    if is_scenario_file(a.scenario):
        method_of(a)
        if a.policy or a.noise_level() or (a.method and a.checkpoint):
            raise UserError("--scenario FILE.xml runs the planner (--method pdm-planner, the "
                            "default), the CommonRoad rule (--method commonroad-rule) or a run "
                            "trained on scenario files (--checkpoint DIR): give one of them "
                            "and leave out --policy and the noise flags")
        if a.num_envs != 1:
            raise UserError("--scenario FILE.xml plays its episodes in one env: leave out "
                            "--num-envs")
        from hrl_mujoco.studies.commonroad_study import evaluate_scenarios

        if a.solutions is not None:
            folder = Path(a.solutions)
            if folder.exists() and not folder.is_dir():
                raise UserError(f"--solutions {folder}: not a folder")
            check_writable(folder / "solution.xml" if folder.is_dir() else folder)
        label, policy, config = _scenario_policy(a)
        metrics = evaluate_scenarios(paths, a.episodes, a.seed,
                                     config, progress=not a.quiet, policy=policy,
                                     label=label, solutions=a.solutions, strict=a.strict)
        if split is not None:
            metrics["split"] = split
        line = scenario_summary_line(metrics)
    else:
        if a.solutions is not None:
            raise UserError("--solutions needs --scenario FILE.xml (CommonRoad scenario files)")
        method = method_of(a)
        metrics = evaluate_policy(a.policy or a.checkpoint or method, a.episodes, a.seed,
                                  scenario_config(a), progress=not a.quiet, num_envs=a.num_envs)
        line = summary_line(metrics)
    metrics["provenance"] = provenance()
    if a.json == "-":
        print_json(metrics)
        return 0
    if a.json:
        write_json(a.json, metrics)
    print(evaluate_line(line, a.json))
    return 0


def cmd_render(a: RenderArgs) -> int:
    from hrl_mujoco.studies.videos import render_video

    out = Path(a.out)  # type: ignore[arg-type]
    if out.suffix.lower() != ".mp4":
        raise UserError(f"--out must end in .mp4, got '{a.out}'")
    check_writable(out)
    check_positive("episodes", a.episodes)
    check_writable(_json_file(a.json))
    _check_safety_layer(a)
    if is_scenario_file(a.scenario):
        method_of(a)
        if a.policy or a.compare or (a.method and a.checkpoint):
            raise UserError("--scenario FILE.xml renders the planner (--method pdm-planner, "
                            "the default), the CommonRoad rule (--method commonroad-rule) or a "
                            "run trained on scenario files (--checkpoint DIR): give one of "
                            "them and leave out --policy and --compare")
        from hrl_mujoco.studies.commonroad_study import render_scenarios

        _, policy, config = _scenario_policy(a)
        summary = render_scenarios(out, scenario_paths(a.scenario), config, camera=a.camera,
                                   width=a.width, height=a.height, seed=a.seed,
                                   episodes=a.episodes, policy=policy)
        if a.json not in (None, "-"):  # else the summary is the output, on stdout
            write_json(a.json, summary)
            print(f"wrote {summary['video']} ({summary['frames']} frames) and {a.json}")
            return 0
        print_json(summary)
        return 0
    specs = ([s.strip() for s in a.compare.split(",")] if a.compare
             else [a.policy or a.checkpoint or method_of(a)])
    if any(not s for s in specs):
        raise UserError(f"--compare has an empty entry: '{a.compare}'")
    summary = render_video(out, specs, scenario_config(a), camera=a.camera, width=a.width,
                           height=a.height, seed=a.seed, episodes=a.episodes,
                           progress=not a.quiet)
    summary["provenance"] = provenance()
    if a.json == "-":
        print_json(summary)
        return 0
    if a.json:
        write_json(a.json, summary)
    print(f"wrote {summary['video']}: {summary['frames']} frames at {summary['fps']:g} fps "
          f"({summary['frames'] / summary['fps']:.1f} s)")
    for episode, plot in zip(summary["episodes"], summary["plots"]):
        print(f"  {episode['policy']}, seed {episode['seed']}: {episode['termination']} after "
              f"{episode['sim_seconds']:.1f} s simulated; episode plot {plot}")
    return 0
