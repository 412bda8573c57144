"""``hrl-mujoco table``: the paper's Table I and Figure 5 over several seeds, with intervals.

Every (method, noise, seed) is one cell: train (except the slot rule), then evaluate the greedy
policy on the same seeded evaluation episodes as every other cell. Cells run in parallel, on a
local process pool (one core each) or as Ray tasks (a local Ray runtime, or a cluster with
``--address``); both call the same ``run_cell``, so they give the same numbers for the same
seeds. A finished cell is kept as ``cells/<cell>/cell.json`` and skipped when the command runs
again; an interrupted training resumes from its checkpoint.

Outputs in DIR: table.md (mean and 95% confidence interval per method and noise, the paper's
columns plus smoothness columns, the paper's numbers beside them, the claims checked),
table.csv, training_curves.png (Figure 5: running success rate and return against episode, one
line per method, band over seeds) and cells.json (every cell).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np

METHODS = ("ddqn-pid", "hddqn", "slot-pid", "hddqn-pid", "hddqn-pid-lstm")  # paper's row order
PAPER = {  # Table I of the paper: reward, lane invasion %, collision %, success %
    ("ddqn-pid", False): (3623.45, 0, 8, 92),
    ("hddqn", False): (4245.65, 15, 4, 96),
    ("slot-pid", False): (4510.70, 0, 1, 99),
    ("slot-pid", True): (3200.82, 0, 19, 81),
    ("hddqn-pid", False): (4675.64, 0, 0, 100),
    ("hddqn-pid", True): (3951.00, 0, 7, 93),
    ("hddqn-pid-lstm", False): (4615.38, 0, 0, 100),
    ("hddqn-pid-lstm", True): (4451.01, 0, 2, 98),
}
COLUMNS = (  # (metrics key, column title, decimals)
    ("total_average_reward", "Total average reward", 0),
    ("lane_invasion_rate", "Lane invasion %", 1),
    ("collision_rate", "Collision %", 1),
    ("success_rate", "Success %", 1),
    ("jerk_long_rms", "Long. jerk RMS m/s³", 2),
    ("jerk_lat_rms", "Lat. jerk RMS m/s³", 2),
    ("accel_lat_p95", "Lat. accel p95 m/s²", 2),
    ("comfort_fraction", "Comfort fraction", 3),
    ("min_gap_m", "Min gap m", 2),
    ("time_to_goal_s", "Time to goal s", 1),
    ("convergence_episode", "Episodes to 90% success", 0),
)
CONVERGENCE_RATE = 90.0  # % running success (window 100) that counts as converged


@dataclasses.dataclass(frozen=True)
class Cell:
    method: str
    noise: bool
    seed: int

    @property
    def name(self) -> str:
        return f"{self.method}__{'noise' if self.noise else 'clean'}__seed{self.seed}"


@dataclasses.dataclass(frozen=True)
class GridSettings:
    episodes: int = 2000  # training episodes per cell (warm start included)
    eval_episodes: int = 200  # evaluation episodes per cell, seeds eval_seed .. + N - 1
    eval_seed: int = 0  # training seeds are >= 2^31, so evaluation scenarios are never trained on
    noise_std: float = 0.25  # observation noise of the noisy rows


def warmup_episodes(episodes: int) -> int:
    """The paper's 100 warm-start episodes; half the run when a run is shorter (CI grids)."""
    return min(100, episodes // 2)


def convergence_episode(progress: list[dict[str, str]], warmup: int) -> float:
    """First training episode whose running success rate (over a full window of learning
    episodes, the warm start not counted) reached 90% (NaN: never)."""
    from hrl_mujoco.training import WINDOW

    for row in progress:
        if (int(row["episode"]) >= warmup + WINDOW - 1
                and float(row["success_rate"]) >= CONVERGENCE_RATE):
            return float(row["episode"])
    return math.nan


def run_cell(cell: Cell, settings: GridSettings, out: str) -> dict[str, Any]:
    """Train (unless slot-pid) and evaluate one cell; the result is also kept on disk."""
    import torch

    from eval.evaluation import evaluate
    from hrl_mujoco.cli import write_json_atomic
    from hrl_mujoco.env import LaneChangeEnv
    from hrl_mujoco.policies import SlotPolicy

    torch.set_num_threads(1)  # one core per cell: the pool spreads the grid over the cores
    folder = Path(out) / "cells" / cell.name
    done = folder / "cell.json"
    if done.exists():
        return json.loads(done.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    noise_std = settings.noise_std if cell.noise else 0.0
    training: dict[str, Any] = {}
    if cell.method == "slot-pid":
        policy: Any = SlotPolicy()
        overrides: dict[str, Any] = {"noise_std": noise_std}
        curve: list[dict[str, str]] = []
    else:
        from hrl_mujoco.training import TrainArgs, load_checkpoint_policy, read_progress, train

        run = folder / "run"
        warmup = warmup_episodes(settings.episodes)
        trained = 0
        if (run / "checkpoint.pt").exists():
            trained = int(load_checkpoint_policy(run).meta["episode"])
        if trained < settings.episodes:
            training = train(TrainArgs(
                method=cell.method, noise=cell.noise, noise_std=noise_std if cell.noise else None,
                episodes=settings.episodes, seed=cell.seed, out=str(run),
                resume=(run / "checkpoint.pt").exists(), quiet=True,
                checkpoint_every=max(1, settings.episodes // 10), warmup_episodes=warmup))
        policy = load_checkpoint_policy(run)
        overrides = dict(policy.env_overrides)
        curve = read_progress(run)
        training["convergence_episode"] = convergence_episode(curve, warmup)
    # Evaluation seeds differ per cell seed: seed s evaluates episodes eval_seed + s * N ...
    eval_seed = settings.eval_seed + cell.seed * settings.eval_episodes
    metrics = evaluate(lambda: LaneChangeEnv(**overrides), policy, settings.eval_episodes,
                       eval_seed, progress=False, desc=cell.name, detailed=True)
    metrics["convergence_episode"] = training.get("convergence_episode", math.nan)
    result = {"cell": dataclasses.asdict(cell), "name": cell.name, "noise_std": noise_std,
              "settings": dataclasses.asdict(settings), "metrics": metrics,
              "training": training, "wall_seconds": time.perf_counter() - start,
              "curve": [{k: row[k] for k in ("episode", "success_rate", "mean_return")}
                        for row in curve]}
    write_json_atomic(done, result)
    return json.loads(done.read_text())


# --- running the grid -------------------------------------------------------------------------
def grid(methods: list[str], seeds: int) -> list[Cell]:
    return [Cell(m, noise, s) for m in methods for noise in (False, True) for s in range(seeds)]


def _bar(total: int, done: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=desc, unit="cell", dynamic_ncols=True)


def run_parallel(tasks: list[tuple[str, tuple]], fn, done: list[bool], runner: str = "local",
                 workers: int = 1, address: str | None = None, progress: bool = True,
                 desc: str = "table") -> list[Any]:
    """``fn(*args)`` for every (name, args) task, on a process pool or as Ray tasks; results in
    task order. Tasks marked done are run in this process (they only read their kept file)."""
    results: dict[int, Any] = {i: fn(*args) for i, ((_, args), d) in enumerate(zip(tasks, done))
                               if d}
    todo = [i for i in range(len(tasks)) if i not in results]
    bar = _bar(len(tasks), len(results), desc) if progress else None

    def finished(i: int, value: Any, left: int) -> None:
        results[i] = value
        if bar is not None:
            bar.update(1)
            bar.set_postfix(running=min(workers, left), left=left, last=tasks[i][0])

    if runner == "ray":
        try:
            import ray
        except ImportError:
            raise RuntimeError("the Ray runner needs ray: pip install 'ray>=2.9'") from None
        started_here = not ray.is_initialized()
        if started_here:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
        try:
            remote = ray.remote(num_cpus=1)(fn)
            pending = {remote.remote(*tasks[i][1]): i for i in todo}
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    i = pending.pop(ref)
                    finished(i, ray.get(ref), len(pending))
        finally:
            if started_here:
                ray.shutdown()
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")  # torch and MuJoCo state are not fork-safe
        with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as pool:
            pending = {pool.submit(fn, *tasks[i][1]): i for i in todo}
            while pending:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in ready:
                    i = pending.pop(future)
                    finished(i, future.result(), len(pending))
    if bar is not None:
        bar.close()
    return [results[i] for i in range(len(tasks))]


def run_grid(cells: list[Cell], settings: GridSettings, out: str, runner: str, workers: int,
             address: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    tasks = [(c.name, (c, settings, out)) for c in cells]
    done = [(Path(out) / "cells" / c.name / "cell.json").exists() for c in cells]
    return run_parallel(tasks, run_cell, done, runner, workers, address, progress)


# --- summarising ------------------------------------------------------------------------------
def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95% confidence interval (Student t over seeds)."""
    from scipy import stats

    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    if x.size == 1:
        return float(x[0]), math.nan
    half = stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)


def summarise(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for method in METHODS:
        for noise in (False, True):
            cells = [r for r in results if r["cell"]["method"] == method
                     and r["cell"]["noise"] == noise]
            if not cells:
                continue
            row: dict[str, Any] = {"method": method, "noise": noise, "seeds": len(cells)}
            for key, _, _ in COLUMNS:
                row[key] = mean_ci([c["metrics"].get(key) for c in cells])
            row["paper"] = PAPER.get((method, noise))
            rows.append(row)
    return rows


def _fmt(value: tuple[float, float], decimals: int) -> str:
    mean, half = value
    if not math.isfinite(mean):
        return "n/a"
    text = f"{mean:.{decimals}f}"
    return text if not math.isfinite(half) else f"{text} ± {half:.{decimals}f}"


def _row(rows, method, noise):
    return next((r for r in rows if r["method"] == method and r["noise"] == noise), None)


def check_claims(rows: list[dict[str, Any]]) -> list[tuple[str, str, str]]:
    """The paper's claims: (claim, verdict, the figures behind it)."""
    claims = []

    def interval(r, key):
        m, h = r[key]
        h = 0.0 if not math.isfinite(h) else h
        return m - h, m + h

    pid = [r for r in rows if r["method"].endswith("pid") or r["method"] == "hddqn-pid-lstm"]
    direct = [r for r in rows if r["method"] == "hddqn"]
    if pid and direct:
        worst_pid = max(interval(r, "lane_invasion_rate")[1] for r in pid)
        direct_lo = min(interval(r, "lane_invasion_rate")[0] for r in direct)
        direct_mean = min(r["lane_invasion_rate"][0] for r in direct)
        verdict = ("does not hold" if worst_pid > 0.0 or direct_mean == 0.0
                   else "holds" if direct_lo > 0.0 else "not significant")
        claims.append(("PID rows show no lane invasions while direct control does", verdict,
                       (f"PID upper bound {worst_pid:.1f}%, direct control mean "
                        f"{direct_mean:.1f}%, lower bound {direct_lo:.1f}%")))
    h, f = _row(rows, "hddqn-pid", False), _row(rows, "ddqn-pid", False)
    if h and f:
        h_lo, _ = interval(h, "success_rate")
        _, f_hi = interval(f, "success_rate")
        verdict = ("holds" if h_lo > f_hi else "does not hold"
                   if h["success_rate"][0] <= f["success_rate"][0] else "not significant")
        claims.append(("the hierarchy beats flat DDQN on success (no noise)", verdict,
                       (f"hddqn-pid {_fmt(h['success_rate'], 1)}%, ddqn-pid "
                       f"{_fmt(f['success_rate'], 1)}%")))
        hc, fc = h["convergence_episode"][0], f["convergence_episode"][0]
        if math.isfinite(hc) and math.isfinite(fc):
            _, h_hi = interval(h, "convergence_episode")
            f_lo, _ = interval(f, "convergence_episode")
            verdict = ("does not hold" if hc >= fc else "holds" if h_hi < f_lo
                       else "not significant")
        else:
            verdict = "undecided (a method never reached 90%)"
        claims.append(("the hierarchy converges in fewer episodes than flat DDQN", verdict,
                       (f"episodes to 90%: hddqn-pid {_fmt(h['convergence_episode'], 0)}, "
                       f"ddqn-pid {_fmt(f['convergence_episode'], 0)}")))
    lstm = _row(rows, "hddqn-pid-lstm", True)
    for other in ("hddqn-pid", "slot-pid"):
        o = _row(rows, other, True)
        if lstm and o:
            l_lo, _ = interval(lstm, "success_rate")
            _, o_hi = interval(o, "success_rate")
            verdict = ("holds" if l_lo > o_hi else "does not hold"
                       if lstm["success_rate"][0] <= o["success_rate"][0] else "not significant")
            claims.append((f"under noise the LSTM variant beats {other} on success", verdict,
                           (f"hddqn-pid-lstm {_fmt(lstm['success_rate'], 1)}%, {other} "
                           f"{_fmt(o['success_rate'], 1)}%")))
    return claims


def write_outputs(results: list[dict[str, Any]], out: Path, command: str) -> list[str]:
    from hrl_mujoco.cli import write_json_atomic

    rows = summarise(results)
    settings = results[0]["settings"]
    lines = ["# Table I, reproduced in MuJoCo\n",
             f"Command: `{command}`\n",
             (f"{settings['episodes']} training episodes and {settings['eval_episodes']} "
             f"evaluation episodes per cell; mean ± 95% confidence interval over seeds "
             f"(Student t); noise_std {settings['noise_std']} on the noisy rows. Paper: one run "
             f"each, in CARLA.\n"),
             "| Method | Noise | Seeds | " + " | ".join(t for _, t, _ in COLUMNS)
             + " | Paper: reward / invasion / collision / success |",
             "|" + " --- |" * (len(COLUMNS) + 4)]
    for r in rows:
        paper = ("{:.0f} / {} / {} / {}".format(*r["paper"]) if r["paper"] else "not in paper")
        lines.append(f"| {r['method']} | {'yes' if r['noise'] else 'no'} | {r['seeds']} | "
                     + " | ".join(_fmt(r[k], d) for k, _, d in COLUMNS) + f" | {paper} |")
    lines += ["", "## The paper's claims", "", "| Claim | Verdict | Figures |",
              "| --- | --- | --- |"]
    lines += [f"| {c} | {v} | {f} |" for c, v, f in check_claims(rows)]
    lines.append("")
    md = out / "table.md"
    tmp = md.with_name(".table.md.tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, md)
    header = ["method", "noise", "seeds"] + [f"{k}{s}" for k, _, _ in COLUMNS
                                              for s in ("_mean", "_ci95")]
    csv_lines = [",".join(header)]
    for r in rows:
        values = [r["method"], str(int(r["noise"])), str(r["seeds"])]
        for k, _, _ in COLUMNS:
            values += ["" if not math.isfinite(v) else repr(v) for v in r[k]]
        csv_lines.append(",".join(values))
    csv = out / "table.csv"
    tmp = csv.with_name(".table.csv.tmp")
    tmp.write_text("\n".join(csv_lines) + "\n")
    os.replace(tmp, csv)
    write_json_atomic(out / "cells.json", {"command": command, "cells": results,
                                          "rows": rows})
    curves = plot_training_curves(results, out / "training_curves.png")
    return [str(md), str(csv), str(out / "cells.json")] + ([curves] if curves else [])


def plot_training_curves(results: list[dict[str, Any]], path: Path) -> str | None:
    """Figure 5: running success rate and return against episode; mean line, band min..max."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trained = [r for r in results if r["curve"]]
    if not trained:
        return None
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    for col, noise in enumerate((False, True)):
        for method in METHODS:
            cells = [r for r in trained if r["cell"]["method"] == method
                     and r["cell"]["noise"] == noise]
            if not cells:
                continue
            n = min(len(c["curve"]) for c in cells)
            episodes = np.array([float(row["episode"]) for row in cells[0]["curve"][:n]])
            for row_index, key in enumerate(("success_rate", "mean_return")):
                values = np.array([[float(row[key]) for row in c["curve"][:n]] for c in cells])
                ax = axes[row_index, col]
                line, = ax.plot(episodes, values.mean(axis=0), label=method)
                ax.fill_between(episodes, values.min(axis=0), values.max(axis=0),
                                color=line.get_color(), alpha=0.2)
        axes[0, col].set_title(f"{'with' if noise else 'without'} observation noise")
        axes[0, col].set_ylabel("running success rate [%] (window 100)")
        axes[1, col].set_ylabel("running mean return")
        axes[1, col].set_xlabel("training episode")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Training curves (paper Fig. 5): mean over seeds, band = min..max")
    fig.tight_layout()
    tmp = path.with_name(".training_curves.partial.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)
    return str(path)
