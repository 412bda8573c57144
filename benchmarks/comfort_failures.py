"""Where and how the planner's episodes break nuPlan's comfort bounds (ego_is_comfortable).

    python benchmarks/comfort_failures.py results/commonroad/benchmark/set/real \
        [--dynamics mujoco] [--traffic replay] [--heading-gain-speed V] [--workers 2] \
        --out results/commonroad/benchmark/real_pdm_planner/comfort.md

Every file of the folder is driven by the PDM planner (the config it drives with,
``planner_config``; ``--heading-gain-speed`` then replaces the PID pair's heading-loop
schedule, 0 to drive without it). For each episode the six signals of eval/planner_score.py's
``comfort_signals`` are computed from its trace, and for each signal that leaves its
COMFORT_BOUNDS the first time it does, how many samples do and the peak. An episode's first
violation within START_WINDOW of the start is a start transient (the car placed at the
planning problem's initial state answers its first decision); "only at the start": no
violation after START_WINDOW.
"""

from __future__ import annotations

import argparse
from collections import Counter
from multiprocessing import Pool
from pathlib import Path

import numpy as np

START_WINDOW = 0.5  # s


def drive(job: tuple[str, str, str, float | None]) -> dict:
    """One file's episode and its comfort signals' violations."""
    import warnings

    from hrl_mujoco.agent.commonroad_planner import PdmPlanner, planner_config
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError
    from hrl_mujoco.envs.config import ScenarioConfig
    from hrl_mujoco.eval.planner_score import COMFORT_BOUNDS, comfort_signals
    from hrl_mujoco.studies.commonroad_study import run_episode

    file, dynamics, traffic, gain_speed = job
    config = planner_config(ScenarioConfig.from_overrides(dynamics=dynamics, traffic=traffic))
    if gain_speed is not None:
        config = config.replace(heading_gain_speed=gain_speed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = CommonRoadEnv(scenario=file, config=config)
    except ScenarioFileError as exc:
        return {"file": Path(file).name, "error": str(exc)}
    record = run_episode(env, 0, PdmPlanner())
    trace = env.ego_trace()
    env.close()
    signals = comfort_signals(trace)
    broken = {}
    for name, (low, high) in COMFORT_BOUNDS.items():
        values = signals[name]
        out = (values < low) | (values > high)
        if out.any():
            peak = int(np.argmax(np.abs(values)))
            broken[name] = {"first_s": float(trace.t[np.flatnonzero(out)[0]]),
                            "samples": int(out.sum()), "peak": float(values[peak])}
    return {"file": Path(file).name, "scenario_id": record["scenario_id"],
            "termination": record["termination"], "time_s": float(record["time_s"]),
            "broken": broken}


def summary(found: list[dict]) -> list[str]:
    """The counts: episodes, uncomfortable ones, start transients, signals."""
    driven = [d for d in found if "error" not in d]
    bad = [d for d in driven if d["broken"]]
    start = [d for d in bad if min(v["first_s"] for v in d["broken"].values()) <= START_WINDOW]
    only = [d for d in bad if max(v["first_s"] for v in d["broken"].values()) <= START_WINDOW]
    signals = Counter(name for d in bad for name in d["broken"])
    at_start = Counter(name for d in only for name in d["broken"])
    return [f"- episodes driven: {len(driven)} (files refused: {len(found) - len(driven)})",
            f"- comfortable: {len(driven) - len(bad)}; uncomfortable: {len(bad)}",
            (f"- uncomfortable with a violation within the first {START_WINDOW} s: "
             f"{len(start)}, only there: {len(only)}"),
            f"- signals out of bounds (episodes): {_counts(signals)}",
            f"- in the episodes uncomfortable only at the start: {_counts(at_start) or 'none'}"]


def _counts(counter: Counter) -> str:
    return ", ".join(f"{k} {v}" for k, v in counter.most_common())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="a folder of CommonRoad files (.xml, .xml.gz)")
    parser.add_argument("--dynamics", default="mujoco")
    parser.add_argument("--traffic", default="replay")
    parser.add_argument("--heading-gain-speed", type=float, default=None,
                        help="the heading loop's schedule speed [m/s] (default: the planner's)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, scenario_files

    try:
        files = [str(p) for p in scenario_files(a.folder)]
    except ScenarioFileError as exc:
        parser.error(str(exc))
    jobs = [(f, a.dynamics, a.traffic, a.heading_gain_speed) for f in files]
    with Pool(a.workers) as pool:
        found = pool.map(drive, jobs)
    gain = ("the planner's" if a.heading_gain_speed is None
            else f"heading_gain_speed={a.heading_gain_speed:g}")
    out = [(f"# Comfort bound violations ({Path(a.folder).name}, {a.dynamics}, {a.traffic} "
            f"traffic, {gain} heading-loop schedule)\n"),
           "From `benchmarks/comfort_failures.py` (its docstring says how).\n", *summary(found),
           "", "| file | ending | signal: first [s], samples, peak |", "| --- | --- | --- |"]
    for d in found:
        if "error" in d:
            out.append(f"| {d['file']} | refused: {d['error']} | |")
        elif d["broken"]:
            cells = "; ".join(f"{k}: {v['first_s']:.2f}, {v['samples']}, {v['peak']:+.2f}"
                              for k, v in d["broken"].items())
            out.append(f"| {d['scenario_id']} | {d['termination']} at {d['time_s']:.1f} s "
                       f"| {cells} |")
    text = "\n".join(out) + "\n"
    Path(a.out).write_text(text)
    print("\n".join(summary(found)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
