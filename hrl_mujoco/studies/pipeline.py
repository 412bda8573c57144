"""``hrl-mujoco pipeline``: the main job on the default scenario, in one folder.

Gains (the committed ones, or re-tuned into the folder), train the paper's agent, evaluate it
and the slot rule on the same seeded episodes, render one rollout with its episode plot.
Rerunning it reuses a finished training of the same method and seed (and says so), continues
an unfinished one, and redoes the rest.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import write_json
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.summaries import seed_range


def pipeline_report(summary: dict[str, Any], out: str) -> str:
    """The pipeline's closing table: the agent's and the rule's rates, then the files."""
    rows = summary["results"]
    width = max(len(r["policy"]) for r in rows) + 2
    n, seed = rows[0]["episodes"], rows[0]["seed"]
    lines = [(f"results on {n} evaluation episodes ({seed_range(seed, n)}), no exploration, "
              "no observation noise:"),
             f"  {'':<{width}}{'success':>9}{'collision':>11}{'lane invasion':>15}"]
    for r in rows:
        lines.append(f"  {r['policy']:<{width}}{r['success_rate']:>8.1f}%"
                     f"{r['collision_rate']:>10.1f}%{r['lane_invasion_rate']:>14.1f}%")
    lines.append(f"files in {out}:")
    for name, what in summary["described_files"]:
        lines.append(f"  {name:<20} {what}")
    lines.append(f"done in {summary['wall_seconds']:.0f} s")
    return "\n".join(lines)


def training_note(warmup: int) -> str:
    """What the training bar's running figures are."""
    from hrl_mujoco.agent.training import WINDOW

    return (f"the first {warmup} episodes are driven by the slot rule (replay only); after "
            f"them the bar's success, collision and ret are over the last {WINDOW} learning "
            f"episodes, with exploration on (eps: the share of random decisions, from 1.0 "
            f"down); the agent itself is scored by the evaluation, without exploration")


def _quiet(text: str) -> None:
    pass


def run_pipeline(out: str, method: str = "hddqn-pid-lstm", episodes: int = 600,
                 eval_episodes: int = 200, seed: int = 0, tune: bool = False,
                 camera: str = "chase", quiet: bool = False,
                 config: ScenarioConfig | None = None,
                 say: Callable[[str], None] = _quiet) -> dict[str, Any]:
    """The job; ``say`` gets a line for each step it starts, reuses or continues. Returns the
    summary (also written to ``out/summary.json``): both policies' rates and the files."""
    from hrl_mujoco.agent.checkpoint import FILENAME
    from hrl_mujoco.agent.greedy import load_checkpoint_policy
    from hrl_mujoco.agent.run_log import CSV_NAME, TB_NAME
    from hrl_mujoco.agent.training import SUMMARY_NAME, TrainConfig, train
    from hrl_mujoco.studies.evaluation import evaluate_policy
    from hrl_mujoco.studies.tuning import run_tune_pid
    from hrl_mujoco.studies.videos import render_video

    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"--out {folder} is a file, not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    config = config or ScenarioConfig()
    if tune:
        say(f"tuning the PID gains into {folder / 'gains.json'}")
        config = config.replace(gains=str(folder / "gains.json"))
        _, failed = run_tune_pid(config.control.gains, folder / "pid",
                                 folder / "pid_report.json", seed, config.vehicle.name)
        if failed:
            raise UserError(f"tune-pid: the specification is not met ({'; '.join(failed)}); "
                            f"see {folder / 'pid_report.json'}")
    run = folder / "train"
    done_episodes = 0
    if (run / FILENAME).exists():
        meta = load_checkpoint_policy(run).meta
        theirs = (meta["method"], meta["args"].get("seed"))
        if theirs != (method, seed):
            raise UserError(f"{run} holds a {theirs[0]} agent trained with seed {theirs[1]}, "
                            f"not {method} with seed {seed}: give another --out, or delete "
                            f"{run} to train afresh")
        done_episodes = int(meta["episode"])
    if done_episodes >= episodes:
        say(f"reusing the agent trained earlier in {run} ({done_episodes} episodes, seed "
            f"{seed}); to train afresh, delete {run} or give another --out")
    else:
        if done_episodes:
            say(f"continuing the unfinished training in {run} at episode {done_episodes} of "
                f"{episodes}")
        else:
            say(f"training {method} in {run}")
        if not quiet:
            say(training_note(TrainConfig.warmup_episodes))
        train(TrainConfig(method=method, episodes=episodes, seed=seed, out=str(run),
                          resume=done_episodes > 0, quiet=quiet), config)
    config = config.replace(noise_std=0.0)
    files = {"run": str(run)}
    results = []
    say(f"evaluating the agent and the slot rule on {eval_episodes} episodes each")
    for name, spec in (("agent", str(run)), ("slot_pid", "slot-pid")):
        metrics = evaluate_policy(spec, eval_episodes, 0, config, progress=not quiet)
        files[f"eval_{name}"] = str(write_json(folder / f"eval_{name}.json",
                                               {**metrics, "provenance": provenance()}))
        results.append({k: metrics[k] for k in ("policy", "success_rate", "collision_rate",
                                                "lane_invasion_rate", "total_average_reward",
                                                "episodes", "seed")})
    video = folder / "rollout.mp4"
    say(f"rendering seed {seed} of the agent into {video}")
    render_video(video, [str(run)], config, camera=camera, seed=seed, progress=not quiet)
    files["video"] = str(video)
    files["plot"] = str(folder / "rollout_episode0.png")
    files["summary"] = str(folder / "summary.json")
    tb = (run / TB_NAME).is_dir()
    described = [
        ("train/", f"the trained agent: {FILENAME}, config.json, {SUMMARY_NAME}, {CSV_NAME} "
                   "(a row per training episode)" + (f", {TB_NAME}/ (TensorBoard)" if tb else
                                          "; no TensorBoard logs: tensorboard is not installed")),
        ("eval_agent.json", "the agent's metrics (every figure of hrl-mujoco evaluate)"),
        ("eval_slot_pid.json", "the slot rule's, on the same episodes"),
        ("rollout.mp4", f"the agent on seed {seed}; its episode plot rollout_episode0.png"),
        ("summary.json", "these results and files"),
    ]
    summary = {"wall_seconds": time.perf_counter() - start, "results": results,
               "files": files, "described_files": described,
               "provenance": provenance(resumed=done_episodes > 0)}
    write_json(folder / "summary.json", summary)
    return summary
