"""Start-up and evaluation over processes: the wall time of ``hrl-mujoco --version`` (the
package's and the command line's imports, nothing run), and of ``hrl-mujoco evaluate
--episodes E --num-envs N`` for N = 1 and 2 (episodes in N forked worker processes, each with
its own env), alternating in rounds, each a fresh process. Also whether the evaluations gave
the same metrics (their JSON less wall time and provenance). Measures and prints (not a test);
``--json`` also writes the figures with the provenance record (command, code version,
libraries, machine and its load at the start and end, wall time) and the 1-minute load before
every command.

    OMP_NUM_THREADS=1 python benchmarks/startup_eval.py [--rounds 3] [--episodes 12] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hrl_mujoco.base.provenance import begin, provenance


def command_line() -> list[str]:
    """The hrl-mujoco entry point beside this interpreter, else the module."""
    script = Path(sys.executable).with_name("hrl-mujoco")
    if script.is_file():
        return [str(script)]
    found = shutil.which("hrl-mujoco")
    return [found] if found else [sys.executable, "-m", "hrl_mujoco.cli"]


def timed(args: list[str]) -> float:
    """Wall seconds of one command (which must succeed)."""
    start = time.perf_counter()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def without_run(path: Path) -> dict[str, Any]:
    return {k: v for k, v in json.loads(path.read_text()).items()
            if k not in ("wall_seconds", "provenance")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--json", default=None, help="also write the figures here")
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    cli = command_line()
    runs: dict[str, list[float]] = {"version": [], "evaluate_1": [], "evaluate_2": []}
    loads: list[float] = []
    metrics: dict[int, list[dict[str, Any]]] = {1: [], 2: []}
    folder = Path(tempfile.mkdtemp())
    for r in range(a.rounds):
        loads.append(os.getloadavg()[0])
        runs["version"].append(timed([*cli, "--version"]))
        order = (1, 2) if r % 2 == 0 else (2, 1)
        for n in order:
            out = folder / f"eval_{r}_{n}.json"
            loads.append(os.getloadavg()[0])
            runs[f"evaluate_{n}"].append(timed([*cli, "evaluate", "--episodes", str(a.episodes),
                                                "--num-envs", str(n), "--quiet", "--json",
                                                str(out)]))
            metrics[n].append(without_run(out))
    loads.append(os.getloadavg()[0])
    first = metrics[1][0]
    equal = all(m == first for n in (1, 2) for m in metrics[n])
    print(f"{a.rounds} rounds, {os.cpu_count()} cores, 1-minute load {min(loads):.1f} to "
          f"{max(loads):.1f}")
    for key, label in (("version", "hrl-mujoco --version"),
                       ("evaluate_1", f"evaluate --episodes {a.episodes} --num-envs 1"),
                       ("evaluate_2", f"evaluate --episodes {a.episodes} --num-envs 2")):
        print(f"{label}: wall {', '.join(f'{s:.1f}' for s in runs[key])} s (median "
              f"{statistics.median(runs[key]):.1f} s)")
    print(f"metrics of every evaluation equal: {equal}")
    if a.json:
        record = {"rounds": a.rounds, "episodes": a.episodes, "wall_seconds": runs,
                  "medians": {k: statistics.median(v) for k, v in runs.items()},
                  "num_envs_2_over_1": [x / y for x, y in zip(runs["evaluate_1"],
                                                              runs["evaluate_2"])],
                  "metrics_equal": equal, "load_average_1min_runs": loads,
                  "provenance": provenance()}
        Path(a.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
