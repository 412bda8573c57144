"""The ``hrl-mujoco`` command line: one entry point, one verb per job.

Each verb's arguments are one dataclass with a line of help per field (CleanRL style); the
parser is built from it. Any user mistake (a bad argument, config value or file) ends with one
line on stderr and exit code 2; nothing already written is touched.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

if __name__ == "__main__":  # one module object, so `python -m` and imports share UserError
    sys.modules.setdefault("hrl_mujoco.cli", sys.modules[__name__])

# The observation noise that --noise switches on (std as a fraction of each value's scale). The
# paper gives no level; at 0.25 the slot rule loses about as much as the paper's (99% -> 81%).
NOISE_STD = 0.25


def arg(default: Any, help: str, **extra: Any) -> Any:
    """A dataclass field carrying its command-line help."""
    return dataclasses.field(default=default, metadata={"help": help, **extra})


@dataclasses.dataclass
class EvaluateArgs:
    """Evaluate a policy over seeded episodes and print the Table I metrics."""

    method: Literal["slot-pid"] = arg("slot-pid", "rule policy to evaluate (without --checkpoint)")
    checkpoint: str | None = arg(None, "a trained run folder (hrl-mujoco train --out DIR)")
    noise: bool = arg(False, f"add Gaussian observation noise (noise_std={NOISE_STD})")
    noise_std: float | None = arg(None, "noise level to use instead of --noise's")
    episodes: int = arg(200, "number of evaluation episodes")
    seed: int = arg(0, "seed of the first episode (episode k uses seed + k)")
    json: str | None = arg(None, "also write the metrics to this JSON file")
    gains: str | None = arg(None, "PID gains file (default: controllers/default_gains.json)")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class RenderArgs:
    """Render rollout videos headless (MP4) with an episode plot (PNG) beside each."""

    out: str | None = arg(None, "output video, FILE.mp4 (required)")
    method: Literal["slot-pid"] = arg("slot-pid", "rule policy to render (without --checkpoint)")
    checkpoint: str | None = arg(None, "a trained run folder (hrl-mujoco train --out DIR)")
    camera: Literal["chase", "top"] = arg("chase", "camera: chase (behind the ego) or top")
    seed: int = arg(0, "seed of the first episode (episode k uses seed + k)")
    episodes: int = arg(1, "episodes, one after the other in the video")
    width: int = arg(640, "frame width in pixels")
    height: int = arg(480, "frame height in pixels")
    noise: bool = arg(False, f"add Gaussian observation noise (noise_std={NOISE_STD})")
    compare: str | None = arg(None, "comma-separated policies (slot-pid or run folders) "
                                    "rendered side by side on the same seed")
    gains: str | None = arg(None, "PID gains file (default: controllers/default_gains.json)")


@dataclasses.dataclass
class TunePidArgs:
    """Identify plants in MuJoCo, design PID gains with python-control, validate, write them."""

    out: str | None = arg(None, "gains file to write (default: controllers/default_gains.json,"
                                " the file the environment reads)")
    plots: str | None = arg(None, "folder for the PNG plots (identification, closed loop, "
                                  "lane change)")
    report: str | None = arg(None, "JSON report: fits, designs, margins, validation figures")
    seed: int = arg(0, "seed of the operating points (same seed, same gains)")


@dataclasses.dataclass
class TableArgs:
    """Train and evaluate every (method, noise, seed) in parallel: Table I and Figure 5."""

    out: str | None = arg(None, "results folder (required); finished cells are kept and skipped")
    seeds: int = arg(3, "seeds per method and noise setting")
    episodes: int = arg(2000, "training episodes per cell (paper: 2000)")
    eval_episodes: int = arg(200, "evaluation episodes per cell (paper: 200)")
    methods: str = arg("ddqn-pid,hddqn,slot-pid,hddqn-pid,hddqn-pid-lstm",
                       "comma-separated methods (the paper's five by default)")
    runner: Literal["local", "ray"] = arg("local", "local process pool, or Ray tasks")
    address: str | None = arg(None, "Ray cluster address (default: a local Ray runtime)")
    workers: int = arg(0, "parallel cells (default: all cores)")
    report_only: bool = arg(False, "only summarise the cells already finished in --out")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class PipelineArgs:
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
class SweepArgs:
    """Evaluate policies over every combination of physics and sensing conditions."""

    out: str | None = arg(None, "results folder (required); finished points are kept")
    param: list[str] | None = arg(None, "NAME=V1,V2,... (repeatable), e.g. "
                                         "tyre_friction=1,0.7,0.4")
    method: Literal["slot-pid", "none"] = arg("slot-pid", "rule policy to include ('none': "
                                                         "only --checkpoint runs)")
    checkpoint: list[str] | None = arg(None, "a trained run folder (repeatable)")
    episodes: int = arg(100, "seeded evaluation episodes per point")
    seed: int = arg(0, "seed of the first evaluation episode")
    runner: Literal["local", "ray"] = arg("local", "local process pool, or Ray tasks")
    address: str | None = arg(None, "Ray cluster address (default: a local Ray runtime)")
    workers: int = arg(0, "parallel points (default: all cores)")
    quiet: bool = arg(False, "no progress bar")


@dataclasses.dataclass
class BenchArgs:
    """Measure simulated seconds per wall second: env, bare mj_step, highway-env."""

    episodes: int = arg(30, "slot-policy episodes to time (in 3 interleaved rounds)")
    render: bool = arg(False, "also time the video renderer at 640x480 (needs EGL or OSMesa)")
    json: str | None = arg(None, "also write the figures to this JSON file")


class UserError(Exception):
    """A mistake in the user's input: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UserError(message)


def _add_dataclass_args(parser: argparse.ArgumentParser, cls: type) -> None:
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        flag = "--" + f.name.replace("_", "-")
        kind, help_text = hints[f.name], f.metadata.get("help", "")
        if kind is bool:
            parser.add_argument(flag, action="store_true", help=help_text)
            continue
        kwargs: dict[str, Any] = {"default": f.default, "help": f"{help_text} (default: "
                                  f"{f.default})", "dest": f.name}
        inner = [a for a in get_args(kind) if a is not type(None)]
        listed = get_origin(kind) is list or (inner and get_origin(inner[0]) is list)
        if get_origin(kind) is Literal:
            kwargs["choices"] = get_args(kind)
        elif listed:  # a repeatable flag: --param A --param B
            item = get_args(kind if get_origin(kind) is list else inner[0])[0]
            kwargs.update(action="append", default=None, type=item)
        elif kind in (int, float, str):
            kwargs["type"] = kind
        else:  # Optional[str] and the like
            kwargs["type"] = inner[0] if inner else str
        parser.add_argument(flag, **kwargs)


def check_writable(path: str | os.PathLike | None) -> None:
    """Fail before any work when an output file could not be written."""
    if path is None:
        return
    folder = Path(path).parent
    if not folder.is_dir():
        raise UserError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise UserError(f"cannot write {path}: folder {folder} is not writable")


def json_safe(value: Any) -> Any:
    """Standard JSON: infinities and NaN (a loop that never settles, no rate limit) -> null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json_atomic(path: str | os.PathLike, data: dict[str, Any]) -> None:
    path = Path(path)
    check_writable(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(json_safe(data), f, indent=2, allow_nan=False)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _check_positive(name: str, value: int) -> None:
    if value <= 0:
        raise UserError(f"--{name} must be > 0, got {value}")


def load_policy(spec: str) -> tuple[str, Any, dict[str, Any]]:
    """'slot-pid' or a trained run folder -> (label, policy, the scenario fields it runs in)."""
    from hrl_mujoco.policies import SlotPolicy

    if spec == "slot-pid":
        return spec, SlotPolicy(), {}
    from hrl_mujoco.training import load_checkpoint_policy

    policy = load_checkpoint_policy(spec)  # a UserError names a bad or missing checkpoint
    overrides = {k: v for k, v in policy.env_overrides.items() if k != "noise_std"}
    folder = Path(spec)
    name = folder.parent.name if folder.name == "run" else folder.name  # table cells: <cell>/run
    return f"{policy.method} ({name})", policy, overrides


def _scenario(a: Any, policy_overrides: dict[str, Any]) -> dict[str, Any]:
    noise_std = getattr(a, "noise_std", None)
    if noise_std is None:
        noise_std = NOISE_STD if a.noise else 0.0
    overrides = {**policy_overrides, "noise_std": noise_std}
    if a.gains is not None:
        overrides["gains"] = a.gains
    return overrides


def cmd_evaluate(a: EvaluateArgs) -> int:
    from eval.evaluation import evaluate
    from hrl_mujoco.env import LaneChangeEnv

    _check_positive("episodes", a.episodes)
    check_writable(a.json)
    label, policy, policy_overrides = load_policy(a.checkpoint or a.method)
    overrides = _scenario(a, policy_overrides)
    LaneChangeEnv(**overrides).close()  # validates config and gains before any work
    metrics = evaluate(lambda: LaneChangeEnv(**overrides), policy, a.episodes, a.seed,
                       progress=not a.quiet, desc=label, detailed=True)
    metrics.update(method=getattr(policy, "method", a.method), policy=label,
                   checkpoint=a.checkpoint, noise_std=overrides["noise_std"])
    print(json.dumps(json_safe(metrics), indent=2))
    if a.json:
        write_json_atomic(a.json, metrics)
    return 0


def cmd_render(a: RenderArgs) -> int:
    import hrl_mujoco
    from eval.video import RenderError, select_gl_backend

    if a.out is None:
        raise UserError("--out FILE.mp4 is required")
    out = Path(a.out)
    if out.suffix.lower() != ".mp4":
        raise UserError(f"--out must end in .mp4, got '{a.out}'")
    check_writable(out)
    _check_positive("episodes", a.episodes)
    specs = ([s.strip() for s in a.compare.split(",")] if a.compare
             else [a.checkpoint or a.method])
    if any(not s for s in specs):
        raise UserError(f"--compare has an empty entry: '{a.compare}'")
    try:
        backend = select_gl_backend(hrl_mujoco.USER_MUJOCO_GL)
        return _render(a, out, specs, backend)
    except RenderError as exc:
        raise UserError(str(exc)) from None


def _render(a: RenderArgs, out: Path, specs: list[str], backend: str) -> int:
    from eval.plots import plot_episode
    from eval.smoothness import smoothness_figures, trace_signals
    from eval.video import EpisodeRenderer, find_ffmpeg, rollout, side_by_side, write_video
    from hrl_mujoco.env import TRACE_FIELDS, LaneChangeEnv

    find_ffmpeg()  # fail before rendering when no ffmpeg
    lanes = []
    for spec in specs:
        label, policy, policy_overrides = load_policy(spec)
        env = LaneChangeEnv(**_scenario(a, policy_overrides))
        lanes.append((label, env, policy,
                      EpisodeRenderer(env, a.camera, a.width, a.height, label=label)))
    frames: list = []
    written, summary = [], []
    for k in range(a.episodes):
        seed = a.seed + k
        videos = []
        for k_lane, (spec, env, policy, renderer) in enumerate(lanes):
            result = rollout(env, policy, seed, renderer)
            videos.append(result["frames"])
            signals = trace_signals(result["trace"], TRACE_FIELDS)
            tag = f"_{k_lane}" if len(lanes) > 1 else ""
            plot = out.with_name(f"{out.stem}{tag}_episode{k}.png")
            plot_episode(signals, plot, f"{spec}, seed {seed}: {result['termination']}",
                         env.config.lane_width)
            written.append(str(plot))
            summary.append({"policy": spec, "seed": seed, "termination": result["termination"],
                            "sim_seconds": result["sim_time"],
                            "total_reward": result["total_reward"],
                            **smoothness_figures(signals)})
        frames.extend(side_by_side(videos) if len(videos) > 1 else videos[0])
    fps = 1.0 / lanes[0][1].config.control_period
    write_video(out, frames, fps)
    for *_, renderer in lanes:
        renderer.close()
    print(json.dumps({"video": str(out), "plots": written, "frames": len(frames), "fps": fps,
                      "backend": backend, "episodes": summary}, indent=2))
    return 0


def cmd_tune_pid(a: TunePidArgs) -> int:
    from controllers.gains import DEFAULT_GAINS_PATH, save_gains
    from hrl_mujoco.tuning import tune, write_plots

    out = Path(a.out) if a.out else DEFAULT_GAINS_PATH
    check_writable(out)
    check_writable(a.report)
    if a.plots is not None and Path(a.plots).exists() and not Path(a.plots).is_dir():
        raise UserError(f"--plots {a.plots} exists and is not a folder")
    result = tune(seed=a.seed)
    if a.report:
        write_json_atomic(a.report, result.report)
    plots = write_plots(result, Path(a.plots)) if a.plots else []
    summary = {"gains": result.report["gains"], "checks": result.report["checks"],
               "wall_seconds": result.report["wall_seconds"]["total"], "plots": plots}
    print(json.dumps(summary, indent=2))
    if not result.meets_spec:
        failed = [k for k, ok in result.report["checks"].items() if not ok]
        failed += result.report["design"]["speed"]["failures"]
        failed += result.report["design"]["heading"]["failures"]
        print(f"hrl-mujoco: error: the specification is not met ({'; '.join(failed)}); best "
              f"design printed above, {out} left unchanged", file=sys.stderr)
        return 1
    save_gains(result.gains, out)
    print(f"wrote {out}", file=sys.stderr)
    return 0


def cmd_table(a: TableArgs) -> int:
    from eval import table

    if a.out is None:
        raise UserError("--out DIR is required")
    for name in ("seeds", "episodes", "eval_episodes"):
        _check_positive(name.replace("_", "-"), getattr(a, name))
    if a.workers < 0:
        raise UserError(f"--workers must be >= 0, got {a.workers}")
    methods = [m.strip() for m in a.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in table.METHODS]
    if unknown or not methods:
        raise UserError(f"--methods: unknown method '{(unknown or [a.methods])[0]}' (known: "
                        f"{', '.join(table.METHODS)})")
    if a.address and a.runner != "ray":
        raise UserError("--address needs --runner ray")
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    settings = table.GridSettings(episodes=a.episodes, eval_episodes=a.eval_episodes,
                                  noise_std=NOISE_STD)
    saved = out / "grid.json"
    if saved.exists():  # a rerun must not mix cells made with other settings
        before = json.loads(saved.read_text())
        if before != dataclasses.asdict(settings):
            raise UserError(f"{out} holds a grid with other settings {before}; use another "
                            f"--out")
    else:
        write_json_atomic(saved, dataclasses.asdict(settings))
    cells = table.grid(methods, a.seeds)
    workers = a.workers or os.cpu_count() or 1
    start = time.perf_counter()
    if a.report_only:
        finished = [c for c in cells if (out / "cells" / c.name / "cell.json").exists()]
        if not finished:
            raise UserError(f"--report-only: no finished cells in {out}")
        results = [table.run_cell(c, settings, str(out)) for c in finished]
    else:
        try:
            results = table.run_grid(cells, settings, str(out), a.runner, workers, a.address,
                                     not a.quiet)
        except RuntimeError as exc:
            raise UserError(str(exc)) from None
    argv = [x for x in sys.argv[2:] if x != "--report-only"]  # the command that made the cells
    command = "hrl-mujoco table " + " ".join(argv) if sys.argv[1:2] == ["table"] else (
        f"hrl-mujoco table --seeds {a.seeds} --episodes {a.episodes} --eval-episodes "
        f"{a.eval_episodes} --methods {a.methods} --runner {a.runner} --out {a.out}")
    written = table.write_outputs(results, out, command)
    print(json.dumps({"cells": len(results), "wall_seconds": time.perf_counter() - start,
                      "files": written}, indent=2))
    print((out / "table.md").read_text())
    return 0


def cmd_pipeline(a: PipelineArgs) -> int:
    from hrl_mujoco.training import TrainArgs, load_checkpoint_policy
    from hrl_mujoco.training import train as run_train

    for name in ("episodes", "eval_episodes"):
        _check_positive(name.replace("_", "-"), getattr(a, name))
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    gains = None
    if a.tune:
        gains = str(out / "gains.json")
        code = cmd_tune_pid(TunePidArgs(out=gains, plots=str(out / "pid"),
                                        report=str(out / "pid_report.json"), seed=a.seed))
        if code:
            return code
    run = out / "train"
    done = (run / "checkpoint.pt").exists() and (
        load_checkpoint_policy(run).meta["episode"] >= a.episodes)
    if not done:
        run_train(TrainArgs(method=a.method, episodes=a.episodes, seed=a.seed, out=str(run),
                            resume=(run / "checkpoint.pt").exists(), gains=gains,
                            quiet=a.quiet))
    files = {"run": str(run)}
    for label, spec in (("agent", str(run)), ("slot_pid", "slot-pid")):
        path = out / f"eval_{label}.json"
        kwargs = {"checkpoint": spec} if spec != "slot-pid" else {"method": "slot-pid"}
        cmd_evaluate(EvaluateArgs(episodes=a.eval_episodes, json=str(path), gains=gains,
                                  quiet=a.quiet, **kwargs))
        files[f"eval_{label}"] = str(path)
    video = out / "rollout.mp4"
    cmd_render(RenderArgs(out=str(video), checkpoint=str(run), camera=a.camera,
                          gains=gains, seed=a.seed))
    files["video"] = str(video)
    files["plot"] = str(out / "rollout_episode0.png")
    summary = {"wall_seconds": time.perf_counter() - start, "files": files}
    write_json_atomic(out / "summary.json", summary)
    print(f"done in {summary['wall_seconds']:.0f} s; files in {out}:")
    for key, path in files.items():
        print(f"  {key}: {path}")
    return 0


def cmd_sweep(a: SweepArgs) -> int:
    from eval import sweep, table

    if a.out is None:
        raise UserError("--out DIR is required")
    if not a.param:
        raise UserError("--param NAME=V1,V2,... is required (at least one)")
    _check_positive("episodes", a.episodes)
    if a.workers < 0:
        raise UserError(f"--workers must be >= 0, got {a.workers}")
    if a.address and a.runner != "ray":
        raise UserError("--address needs --runner ray")
    params = [sweep.parse_param(p) for p in a.param]  # ValueError names the bad one
    policies = ([] if a.method == "none" else [a.method]) + list(a.checkpoint or [])
    if not policies:
        raise UserError("nothing to sweep: give --checkpoint DIR or leave --method slot-pid")
    labels = [load_policy(p)[0] for p in policies]  # a bad checkpoint fails before any work
    if len(set(labels)) != len(labels):
        raise UserError(f"two policies share the label {labels}; give distinct run folders")
    points = sweep.points(policies, params)
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    tasks = [(p.name, (p, a.episodes, a.seed, str(out))) for p in points]
    done = [(out / "points" / f"{p.name}.json").exists() for p in points]
    start = time.perf_counter()
    try:
        results = table.run_parallel(tasks, sweep.run_point, done, a.runner,
                                     a.workers or os.cpu_count() or 1, a.address,
                                     not a.quiet, desc="sweep")
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
    command = "hrl-mujoco " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["sweep"] else "sweep"
    written = sweep.write_outputs(results, params, out, command)
    print(json.dumps({"points": len(results), "wall_seconds": time.perf_counter() - start,
                      "files": written}, indent=2))
    print((out / "sweep.md").read_text())
    return 0


def cmd_bench(a: BenchArgs) -> int:
    from hrl_mujoco.bench import run_bench

    _check_positive("episodes", a.episodes)
    check_writable(a.json)
    figures = run_bench(a.episodes)
    if a.render:
        import hrl_mujoco
        from eval.video import RenderError, select_gl_backend
        from hrl_mujoco.bench import render_fps

        try:
            select_gl_backend(hrl_mujoco.USER_MUJOCO_GL)
        except RenderError as exc:
            raise UserError(str(exc)) from None
        figures.update(render_fps())
    print(json.dumps(figures, indent=2))
    if a.json:
        write_json_atomic(a.json, figures)
    return 0


def cmd_train(a: Any) -> int:
    from hrl_mujoco.training import cmd_train as run_train

    return run_train(a)


def _train_args() -> type:
    from hrl_mujoco.training import TrainArgs

    return TrainArgs


VERBS: dict[str, tuple[type, Callable[[Any], int]]] = {
    "train": (_train_args(), cmd_train),
    "evaluate": (EvaluateArgs, cmd_evaluate),
    "render": (RenderArgs, cmd_render),
    "tune-pid": (TunePidArgs, cmd_tune_pid),
    "table": (TableArgs, cmd_table),
    "sweep": (SweepArgs, cmd_sweep),
    "pipeline": (PipelineArgs, cmd_pipeline),
    "bench": (BenchArgs, cmd_bench),
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hrl-mujoco", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser)
    for name, (cls, _) in VERBS.items():
        p = sub.add_parser(name, help=cls.__doc__, description=cls.__doc__)
        _add_dataclass_args(p, cls)
    return parser


def main(argv: list[str] | None = None) -> int:
    from controllers.gains import GainsError

    try:
        ns = build_parser().parse_args(argv)
        cls, run = VERBS[ns.verb]
        args = cls(**{f.name: getattr(ns, f.name) for f in dataclasses.fields(cls)})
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
