"""The ``hrl-mujoco`` command line: one entry point, one verb per job. Parse, call, print.

Each verb's arguments are one dataclass with a line of help per field (CleanRL style); the
parser is built from it (hrl_mujoco/cli/arguments.py). The work is done by library functions
elsewhere in the package; nothing imports this module. Any user mistake (a bad argument,
config value or file) ends with one line on stderr and exit code 2; nothing already written is
touched.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from hrl_mujoco import __version__
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.base.files import check_writable, json_text, write_json
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.cli.arguments import (
    NoiseArgs,
    ScenarioArgs,
    TrainArgs,
    add_dataclass_args,
)
from hrl_mujoco.cli.benchmark import BenchmarkArgs, cmd_benchmark
from hrl_mujoco.cli.scenario_files import file_config, is_scenario_file, scenario_paths
from hrl_mujoco.cli.scenario_study import ScenarioStudyArgs, cmd_scenario_study
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.pipeline import pipeline_report
from hrl_mujoco.studies.summaries import evaluate_line, scenario_summary_line, summary_line

DESCRIPTION = ("a MuJoCo testbed for hierarchical RL trajectory planning (urban lane change): "
               "train, evaluate, render, tune PID gains, reproduce Table I")


@dataclasses.dataclass
class EvaluateArgs(ScenarioArgs, NoiseArgs):
    """Evaluate a policy over seeded episodes and print the Table I metrics."""

    method: Literal["slot-pid", "slot-direct", "slot-mpc"] = arg(
        "slot-pid", "rule policy to evaluate (without --checkpoint)")
    checkpoint: str | None = arg(None, "a trained run folder (hrl-mujoco train --out DIR)")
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


@dataclasses.dataclass
class RenderArgs(ScenarioArgs, NoiseArgs):
    """Render rollout videos headless (MP4) with an episode plot (PNG) beside each."""

    out: str | None = arg(None, "output video, FILE.mp4", required=True)
    method: Literal["slot-pid", "slot-direct", "slot-mpc"] = arg(
        "slot-pid", "rule policy to render (without --checkpoint)")
    checkpoint: str | None = arg(None, "a trained run folder (hrl-mujoco train --out DIR)")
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


@dataclasses.dataclass
class RunnerArgs:
    """Where a study's cells run (hrl_mujoco/studies/runner.py)."""

    runner: Literal["local", "ray"] = arg("local", "local process pool, or Ray tasks")
    address: str | None = arg(None, "Ray cluster address (default: a local Ray runtime)")
    workers: int = arg(0, "cells run in parallel (0: all cores)")


@dataclasses.dataclass
class TableArgs(ScenarioArgs, RunnerArgs):
    """Train and evaluate every (method, noise, seed) in parallel: Table I and Figure 5."""

    out: str | None = arg(None, "results folder; finished cells are kept and skipped",
                          required=True)
    seeds: int = arg(3, "seeds per method and noise setting")
    episodes: int = arg(2000, "training episodes per cell (paper: 2000)")
    eval_episodes: int = arg(200, "evaluation episodes per cell (paper: 200)")
    methods: str = arg("ddqn-pid,hddqn,slot-pid,hddqn-pid,hddqn-pid-lstm",
                       "comma-separated methods (the paper's five)")
    report_only: bool = arg(False, "only summarise the cells already finished in --out")
    track: bool = arg(False, "log the cells' training to Weights & Biases too (offline unless "
                             "WANDB_MODE says otherwise)")
    reevaluate: bool = arg(False, "score the finished cells' kept policies again on other "
                                  "evaluation seeds (--eval-seed), without retraining")
    eval_seed: int = arg(0, "first evaluation seed: cell seed s evaluates eval-seed + "
                            "s * eval-episodes onwards (training seeds are >= 2^31)")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class TransferArgs(RunnerArgs):
    """Train each method on each vehicle model, evaluate every policy on every model."""

    out: str | None = arg(None, "results folder; finished units are kept and skipped",
                          required=True)
    methods: str | None = arg(None, "comma-separated methods (rules are evaluated, not "
                                    "trained; default slot-pid,hddqn-pid-lstm, on scenario "
                                    "files commonroad-rule,hddqn-pid-lstm)")
    dynamics: str = arg("mujoco,single_track,kinematic", "comma-separated vehicle models to "
                                                        "train on")
    evaluate_on: str = arg("mujoco,single_track,kinematic", "comma-separated vehicle models "
                                                            "to evaluate on")
    scenarios: str = arg("paper", "comma-separated scenario presets (paper, dense, urban50, "
                                  "wet, icy), or CommonRoad scenario files (FILE.xml, a "
                                  "folder, A.xml,B.xml): one matrix across them")
    seeds: int = arg(3, "seeds per method, scenario and model")
    episodes: int = arg(2000, "training episodes per unit (paper: 2000)")
    eval_episodes: int = arg(200, "evaluation episodes per unit and model (paper: 200)")
    eval_seed: int = arg(0, "first evaluation seed: unit seed s evaluates eval-seed + "
                            "s * eval-episodes onwards (training seeds are >= 2^31)")
    set: list[str] | None = arg(None, "FIELD=VALUE (repeatable): a scenario field for every "
                                      "unit, e.g. noise_std=0.1")
    vehicle: str = arg("default", "vehicle: default, ford_escort, bmw_320i, vw_vanagon, or a "
                                  ".json/.toml file of vehicle fields")
    controller: str | None = arg(None, "waypoint tracker of every unit: pid or mpc (default: "
                                       "each method's)")
    quiet: bool = arg(False, "no progress bar")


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


@dataclasses.dataclass
class SweepArgs(ScenarioArgs, RunnerArgs):
    """Evaluate policies over every combination of physics and sensing conditions."""

    out: str | None = arg(None, "results folder; finished points are kept", required=True)
    param: list[str] | None = arg(None, "NAME=V1,V2,... (repeatable), e.g. "
                                         "tyre_friction=1,0.7,0.4", required=True)
    method: Literal["slot-pid", "slot-direct", "slot-mpc", "none"] = arg(
        "slot-pid", "rule policy to include ('none': only --checkpoint runs)")
    checkpoint: list[str] | None = arg(None, "a trained run folder (repeatable)")
    policy: list[str] | None = arg(None, "an outside policy, module:callable or sb3:PATH.zip "
                                         "(repeatable)")
    episodes: int = arg(100, "seeded evaluation episodes per point")
    seed: int = arg(0, "seed of the first evaluation episode")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class BenchArgs(ScenarioArgs):
    """Measure simulated seconds per wall second: env, bare mj_step, highway-env."""

    episodes: int = arg(30, "slot-policy episodes to time (in 3 interleaved rounds)")
    render: bool = arg(False, "also time the video renderer at 640x480 (needs EGL or OSMesa)")
    json: str | None = arg(None, "also write the figures to this JSON file")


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


@dataclasses.dataclass
class ReportArgs:
    """Write the tables in README.md, docs/ and results/ from the committed result files."""

    check: bool = arg(False, "write nothing: exit 1 naming each block that differs from what "
                             "would be written, 0 when none does")
    root: str = arg(".", "the repository's folder")


def _check_positive(name: str, value: int) -> None:
    if value <= 0:
        raise UserError(f"--{name.replace('_', '-')} must be > 0, got {value}")


def _check_eval_seeds(a: Any) -> None:
    """A grid's evaluation seeds (eval_seed + seed * eval_episodes onwards) below 2^31."""
    if a.eval_seed < 0 or a.eval_seed + a.seeds * a.eval_episodes > 2 ** 31:
        raise UserError("--eval-seed must keep the evaluation seeds in [0, 2^31): training "
                        "seeds are above")


def _check_runner(a: RunnerArgs) -> None:
    if a.workers < 0:
        raise UserError(f"--workers must be >= 0, got {a.workers}")
    if a.address and a.runner != "ray":
        raise UserError("--address needs --runner ray")


def _scenario(a: Any) -> dict[str, Any]:
    """The scenario fields the verb's flags set (vehicle, gains, noise), for the studies that
    record them and build each cell's config."""
    overrides = a.scenario_overrides()
    if isinstance(a, NoiseArgs):
        overrides["noise_std"] = a.noise_level()
    return overrides


def _config(a: Any) -> ScenarioConfig:
    """The scenario the verb's flags describe, built once."""
    return ScenarioConfig.from_overrides(**_scenario(a))


def _print_json(data: Any) -> None:
    print(json_text(data), end="")


_argv: list[str] = []  # the arguments main() was called with

# Verbs that run a network: torch on one CPU thread there, as training sets it (TrainConfig
# threads); torch's default (a thread per core) is slower for these small networks.
NETWORK_VERBS = frozenset({"evaluate", "render", "sweep", "table", "transfer", "pipeline",
                           "scenario-study"})


def _one_torch_thread() -> None:
    import torch

    torch.set_num_threads(1)


def _command(every_flag: bool = False) -> str:
    """The command line that made a study's results (recorded in its outputs); an absolute
    path inside the working directory is written relative to it. ``--report-only`` is left
    out unless ``every_flag`` (the provenance record keeps the line as typed)."""
    here = Path.cwd()

    def shown(x: str) -> str:
        path = Path(x)
        if path.is_absolute() and path.is_relative_to(here):
            return str(path.relative_to(here))
        return x

    return "hrl-mujoco " + " ".join(shown(x) for x in _argv
                                    if every_flag or x != "--report-only")


def _scenario_record(a: Any) -> dict[str, Any] | None:
    """The scenario flags a verb ran with, for the provenance record of its result files:
    preset or file, every --set value (parsed), and the vehicle, gains, model, tracker and
    noise flags. None for verbs without scenario flags."""
    from hrl_mujoco.envs.scenarios import PRESETS, parse_set

    record: dict[str, Any] = {}
    spec = getattr(a, "scenario", None)
    if isinstance(spec, str):
        record["preset" if spec in PRESETS else "file"] = spec
    if isinstance(getattr(a, "scenarios", None), str):
        record["files" if is_scenario_file(a.scenarios) else "presets"] = [
            s.strip() for s in a.scenarios.split(",") if s.strip()]
    if hasattr(a, "set"):
        try:
            record["set"] = parse_set(a.set or [])
        except ValueError:
            record["set"] = list(a.set or [])
    for name in ("vehicle", "gains", "dynamics", "controller"):
        if hasattr(a, name):
            record[name] = getattr(a, name)
    if isinstance(a, NoiseArgs):
        record["noise_std"] = a.noise_level()
    return record or None


def _json_file(path: str | None) -> str | None:
    """A --json value naming a file (None: the flag alone, stdout, or no flag)."""
    return None if path in (None, "-") else path


def _scenario_policy(a: Any) -> tuple[str, Any, ScenarioConfig]:
    """On scenario files: the CommonRoad rule (policy None), or the greedy policy of the run
    in --checkpoint (trained on scenario files), with the scenario fields it runs with."""
    if not a.checkpoint:
        return "commonroad-rule", None, file_config(a)
    from hrl_mujoco.agent.policies import load_policy

    return load_policy(a.checkpoint, file_config(a), scenario_files=True)


def cmd_evaluate(a: EvaluateArgs) -> int:
    from hrl_mujoco.studies.evaluation import evaluate_policy

    _check_positive("episodes", a.episodes)
    _check_positive("num_envs", a.num_envs)
    check_writable(_json_file(a.json))
    if is_scenario_file(a.scenario):
        if a.policy or a.method != "slot-pid" or a.noise_level():
            raise UserError("--scenario FILE.xml runs the CommonRoad rule, or a run trained on "
                            "scenario files with --checkpoint DIR: leave out --method, "
                            "--policy and the noise flags")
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
        metrics = evaluate_scenarios(scenario_paths(a.scenario), a.episodes, a.seed,
                                     config, progress=not a.quiet, policy=policy,
                                     label=label, solutions=a.solutions)
        line = scenario_summary_line(metrics)
    else:
        if a.solutions is not None:
            raise UserError("--solutions needs --scenario FILE.xml (CommonRoad scenario files)")
        metrics = evaluate_policy(a.policy or a.checkpoint or a.method, a.episodes, a.seed,
                                  _config(a), progress=not a.quiet, num_envs=a.num_envs)
        line = summary_line(metrics)
    metrics["provenance"] = provenance()
    if a.json == "-":
        _print_json(metrics)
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
    _check_positive("episodes", a.episodes)
    check_writable(_json_file(a.json))
    if is_scenario_file(a.scenario):
        if a.policy or a.compare or a.method != "slot-pid":
            raise UserError("--scenario FILE.xml renders the CommonRoad rule, or a run "
                            "trained on scenario files with --checkpoint DIR: leave out "
                            "--method, --policy and --compare")
        from hrl_mujoco.studies.commonroad_study import render_scenarios

        _, policy, config = _scenario_policy(a)
        _print_json(render_scenarios(out, scenario_paths(a.scenario), config,
                                     camera=a.camera, width=a.width, height=a.height,
                                     seed=a.seed, episodes=a.episodes, policy=policy))
        return 0
    specs = ([s.strip() for s in a.compare.split(",")] if a.compare
             else [a.policy or a.checkpoint or a.method])
    if any(not s for s in specs):
        raise UserError(f"--compare has an empty entry: '{a.compare}'")
    summary = render_video(out, specs, _config(a), camera=a.camera, width=a.width,
                           height=a.height, seed=a.seed, episodes=a.episodes,
                           progress=not a.quiet)
    summary["provenance"] = provenance()
    if a.json == "-":
        _print_json(summary)
        return 0
    if a.json:
        write_json(a.json, summary)
    print(f"wrote {summary['video']}: {summary['frames']} frames at {summary['fps']:g} fps "
          f"({summary['frames'] / summary['fps']:.1f} s)")
    for episode, plot in zip(summary["episodes"], summary["plots"]):
        print(f"  {episode['policy']}, seed {episode['seed']}: {episode['termination']} after "
              f"{episode['sim_seconds']:.1f} s simulated; episode plot {plot}")
    return 0


def cmd_tune_pid(a: TunePidArgs) -> int:
    from hrl_mujoco.studies.tuning import run_tune_pid

    check_writable(a.out)
    check_writable(a.report)
    if a.plots is not None and Path(a.plots).exists() and not Path(a.plots).is_dir():
        raise UserError(f"--plots {a.plots} exists and is not a folder")
    summary, failed = run_tune_pid(a.out, a.plots, a.report, a.seed, a.vehicle)
    _print_json(summary)
    if failed:
        print(f"hrl-mujoco: error: the specification is not met ({'; '.join(failed)}); best "
              f"design printed above, {a.out} left unchanged", file=sys.stderr)
        return 1
    print(f"wrote {a.out}; use it with --gains {a.out}", file=sys.stderr)
    return 0


def cmd_train(a: TrainArgs) -> int:
    from hrl_mujoco.agent.training import train

    if a.noise_std is not None and not a.noise_std >= 0.0:
        raise UserError(f"--noise-std must be >= 0, got {a.noise_std!r}")
    files = is_scenario_file(a.scenario)
    config = file_config(a) if files else a.scenario_config()
    if not a.quiet:
        from hrl_mujoco.studies.pipeline import training_note

        note = training_note(a.warmup_episodes)
        if files:
            note = note.replace("the slot rule", "the CommonRoad rule").replace(
                "success", "success (goal)", 1)
        print(f"train: {note}", file=sys.stderr)
    try:
        if files:
            from hrl_mujoco.agent.scenario_training import train_scenarios

            summary = train_scenarios(a.train_config(), scenario_paths(a.scenario), config,
                                      a.noise_level())
        else:
            from hrl_mujoco.envs.scenarios import parse_set

            summary = train(a.train_config(), config, a.noise_level(),
                            user_fields=parse_set(a.set or []))
    except KeyboardInterrupt as exc:  # the checkpoint is saved; training said where
        return 128 + getattr(exc, "signum", 2)  # 130 for SIGINT, 143 for SIGTERM
    _print_json(summary)
    print(f"score the agent without exploration: hrl-mujoco evaluate --checkpoint {a.out}",
          file=sys.stderr)
    return 0



def cmd_table(a: TableArgs) -> int:
    from hrl_mujoco.studies.table import GridSettings, parse_methods, run_table

    for name in ("seeds", "episodes", "eval_episodes"):
        _check_positive(name, getattr(a, name))
    _check_runner(a)
    methods = parse_methods(a.methods)
    _check_eval_seeds(a)
    if a.reevaluate and a.eval_seed == 0:
        raise UserError("--reevaluate needs --eval-seed other than the grid's own (0)")
    if a.reevaluate and a.report_only:
        raise UserError("--reevaluate and --report-only exclude each other")
    settings = GridSettings(episodes=a.episodes, eval_episodes=a.eval_episodes,
                            eval_seed=0 if a.reevaluate else a.eval_seed, scenario=_scenario(a),
                            track=a.track)
    summary = run_table(a.out, methods, a.seeds, settings, a.runner,  # type: ignore[arg-type]
                        a.workers or os.cpu_count() or 1, a.address, a.report_only,
                        not a.quiet, _command(),
                        reevaluate_seed=a.eval_seed if a.reevaluate else None)
    _print_json(summary)
    print(Path(summary["files"][0]).read_text())
    return 0


def cmd_transfer(a: TransferArgs) -> int:
    from hrl_mujoco.agent.methods import METHODS
    from hrl_mujoco.envs.config import DYNAMICS
    from hrl_mujoco.envs.scenarios import PRESETS, parse_set
    from hrl_mujoco.studies.transfer import TransferSettings, parse_list, run_transfer

    files = is_scenario_file(a.scenarios)
    for name in ("seeds", "episodes", "eval_episodes"):
        _check_positive(name, getattr(a, name))
    _check_runner(a)
    _check_eval_seeds(a)
    if files:
        from hrl_mujoco.studies.scenario_transfer import DEFAULT_METHODS, parse_methods

        methods = parse_methods(a.methods or DEFAULT_METHODS)
    else:
        methods = parse_list("methods", a.methods or "slot-pid,hddqn-pid-lstm", list(METHODS))
    dynamics = parse_list("dynamics", a.dynamics, DYNAMICS)
    evaluate_on = parse_list("evaluate-on", a.evaluate_on, DYNAMICS)
    scenarios = [] if files else parse_list("scenarios", a.scenarios, list(PRESETS))
    fields = parse_set(a.set or [])
    if a.vehicle != "default":
        fields["vehicle"] = a.vehicle
    if a.controller is not None:
        fields["controller"] = a.controller
    for name, flag in (("dynamics", "--dynamics (or --evaluate-on)"),
                       ("scenario", "--scenarios")):
        if name in fields:
            raise UserError(f"--set {name}=...: use {flag}")
    if files:
        from hrl_mujoco.studies.scenario_transfer import run_scenario_transfer

        summary = run_scenario_transfer(
            a.out, methods, dynamics, scenario_paths(a.scenarios), a.seeds,  # type: ignore[arg-type]
            {"episodes": a.episodes, "eval_episodes": a.eval_episodes,
             "eval_seed": a.eval_seed, "evaluate_on": tuple(evaluate_on), "scenario": fields},
            a.runner, a.workers or os.cpu_count() or 1, a.address, not a.quiet, _command())
        _print_json(summary)
        print(Path(summary["files"][0]).read_text())
        return 0
    settings = TransferSettings(episodes=a.episodes, eval_episodes=a.eval_episodes,
                                eval_seed=a.eval_seed, evaluate_on=tuple(evaluate_on),
                                scenario=fields)
    workers = a.workers or os.cpu_count() or 1
    summary = run_transfer(a.out, methods, dynamics, scenarios, a.seeds, settings,  # type: ignore[arg-type]
                           a.runner, workers, a.address, not a.quiet, _command())
    _print_json(summary)
    print(Path(summary["files"][0]).read_text())
    return 0


def cmd_sweep(a: SweepArgs) -> int:
    from hrl_mujoco.studies.sweep import parse_param, run_sweep

    _check_positive("episodes", a.episodes)
    _check_runner(a)
    params = [parse_param(p) for p in a.param or []]  # ValueError names the bad one
    policies = (([] if a.method == "none" else [a.method]) + list(a.checkpoint or [])
                + list(a.policy or []))
    if not policies:
        raise UserError("nothing to sweep: give --checkpoint DIR or --policy, or leave --method "
                        "slot-pid")
    summary = run_sweep(a.out, policies, params, a.episodes, a.seed,  # type: ignore[arg-type]
                        _scenario(a), a.runner, a.workers or os.cpu_count() or 1, a.address, not a.quiet,
                        _command())
    _print_json(summary)
    print((Path(a.out) / "sweep.md").read_text())  # type: ignore[arg-type]
    return 0


def cmd_pipeline(a: PipelineArgs) -> int:
    from hrl_mujoco.studies.pipeline import run_pipeline

    for name in ("episodes", "eval_episodes"):
        _check_positive(name, getattr(a, name))
    if a.tune and a.gains:
        raise UserError("--tune writes its own gains: leave out --gains")
    def say(text: str) -> None:
        print(f"pipeline: {text}", file=sys.stderr)

    say(f"{a.method}, {a.episodes} training episodes (seed {a.seed}), then {a.eval_episodes} "
        f"evaluation episodes each of the agent and the slot rule, then a video, in {a.out}")
    summary = run_pipeline(a.out, a.method, a.episodes, a.eval_episodes, a.seed, a.tune,
                           a.camera, a.quiet, _config(a), say=say)
    print(pipeline_report(summary, a.out))
    return 0


def cmd_bench(a: BenchArgs) -> int:
    from hrl_mujoco.studies.bench import render_fps, run_bench

    _check_positive("episodes", a.episodes)
    check_writable(a.json)
    if a.render:
        from hrl_mujoco.envs.rendering import RenderError, select_backend

        try:
            select_backend()
        except RenderError as exc:
            raise UserError(str(exc)) from None
    if is_scenario_file(a.scenario):
        from hrl_mujoco.studies.commonroad_study import bench_scenarios

        figures = bench_scenarios(scenario_paths(a.scenario), file_config(a), a.episodes)
        figures["provenance"] = provenance()
        _print_json(figures)
        if a.json:
            write_json(a.json, figures)
        return 0
    figures = run_bench(a.episodes, config=_config(a))
    if a.render:
        figures.update(render_fps(config=_config(a)))
    figures["provenance"] = provenance()
    _print_json(figures)
    if a.json:
        write_json(a.json, figures)
    return 0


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
    _print_json(summary)
    return 0


def cmd_report(a: ReportArgs) -> int:
    from hrl_mujoco.studies.report import block_count, differences, write

    root = Path(a.root)
    if not root.is_dir():
        raise UserError(f"--root {root} is not a folder")
    if a.check:
        found = differences(root)
        for line in found:
            print(line)
        if found:
            print(f"report: {len(found)} of {block_count(root)} blocks differ; "
                  f"hrl-mujoco report writes them", file=sys.stderr)
            return 1
        print(f"report: all {block_count(root)} blocks equal their sources")
        return 0
    changed = write(root)
    print(f"report: {block_count(root)} blocks; rewrote {', '.join(changed) or 'nothing'}")
    return 0


def _verbs() -> dict[str, tuple[type, Callable[[Any], int]]]:

    return {
        "pipeline": (PipelineArgs, cmd_pipeline),
        "train": (TrainArgs, cmd_train),
        "evaluate": (EvaluateArgs, cmd_evaluate),
        "render": (RenderArgs, cmd_render),
        "tune-pid": (TunePidArgs, cmd_tune_pid),
        "table": (TableArgs, cmd_table),
        "sweep": (SweepArgs, cmd_sweep),
        "transfer": (TransferArgs, cmd_transfer),
        "bench": (BenchArgs, cmd_bench),
        "vehicle-check": (VehicleCheckArgs, cmd_vehicle_check),
        "report": (ReportArgs, cmd_report),
        "scenario-study": (ScenarioStudyArgs, cmd_scenario_study),
        "benchmark": (BenchmarkArgs, cmd_benchmark),
    }


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UserError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hrl-mujoco", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"hrl-mujoco {__version__}")
    sub = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser,
                                metavar="VERB")
    for name, (cls, _) in _verbs().items():
        p = sub.add_parser(name, help=cls.__doc__, description=cls.__doc__)
        add_dataclass_args(p, cls)
    return parser


def _verb_list() -> str:
    lines = [f"hrl-mujoco {__version__}: {DESCRIPTION}", "", "verbs:"]
    lines += [f"  {name:<13} {cls.__doc__}" for name, (cls, _) in _verbs().items()]
    lines += ["", "hrl-mujoco VERB --help shows a verb's flags."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from hrl_mujoco.controllers.gains import GainsError

    argv = sys.argv[1:] if argv is None else argv
    _argv[:] = argv
    if not argv:
        print(_verb_list())
        return 0
    try:
        ns = build_parser().parse_args(argv)
        cls, run = _verbs()[ns.verb]
        if ns.verb in NETWORK_VERBS:
            _one_torch_thread()
        args = cls(**{f.name: getattr(ns, f.name) for f in dataclasses.fields(cls)})
        begin(_command(every_flag=True), _scenario_record(args))
        return run(args)
    except (UserError, GainsError, ValueError) as exc:
        print(f"hrl-mujoco: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hrl-mujoco: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"hrl-mujoco: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
