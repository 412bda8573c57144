"""Speed of a scenario set through ``hrl-mujoco benchmark``, and of the busiest scene alone (not a
test; run it on an otherwise idle machine: the record keeps the 1-minute load at the start and
the end).

    OMP_NUM_THREADS=1 python benchmarks/scenario_set_speed.py --scenario FOLDER [--workers 2]
        [--method M] [--scene FILE.xml] [--episodes 3] [--json PATH]

1. ``hrl-mujoco benchmark --scenario FOLDER --dynamics mujoco --traffic replay --workers N``
   into a fresh folder, timed from outside (wall seconds of the whole command: reading every
   file, building its scene, one episode each, the tables), with the set's file count.
2. The scene with the most recorded obstacles of the set (or ``--scene``), alone in this
   process: ``--episodes`` rule episodes each with replay and with reactive traffic, simulated
   seconds over wall seconds of the episodes (the env built beforehand, not counted), and the
   bare ``mj_step`` of the scene (commonroad_study.raw_step_factor).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hrl_mujoco.base.provenance import begin, provenance


def busiest(folder: Path) -> Path:
    """The file of ``folder`` with the most obstacles (counted in its XML)."""
    files = sorted([*folder.glob("*.xml"), *folder.glob("*.xml.gz")])
    return max(files, key=lambda f: _read(f).count("<dynamicObstacle") +
               _read(f).count("<staticObstacle"))


def _read(path: Path) -> str:
    if path.suffix == ".gz":
        import gzip

        return gzip.decompress(path.read_bytes()).decode(errors="replace")
    return path.read_text(errors="replace")


def set_run(folder: str, workers: int, method: str | None) -> dict:
    with tempfile.TemporaryDirectory(prefix="scenario_set_speed_") as tmp:
        out = Path(tmp) / "run"
        command = [sys.executable, "-m", "hrl_mujoco.cli", "benchmark", "--scenario", folder,
                   "--dynamics", "mujoco", "--traffic", "replay", "--workers", str(workers)]
        if method:
            command += ["--method", method]
        command += ["--out", str(out)]  # last: the recorded command leaves it out
        start = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - start
        summary = json.loads((out / "summary.json").read_text())
    return {"command": " ".join(["hrl-mujoco", *command[3:-2]]), "wall_seconds": wall,
            "records": summary.get("records"), "files": summary.get("files"),
            "skipped": len(summary.get("skipped", []))}


def scene_speed(path: Path, episodes: int) -> dict:
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.studies.commonroad_study import raw_step_factor, run_episode

    found: dict = {"file": path.name}
    for traffic in ("replay", "reactive"):
        env = CommonRoadEnv(scenario=path, traffic=traffic)
        env.reset(seed=0)
        sim = wall = 0.0
        for k in range(episodes):
            start = time.perf_counter()
            record = run_episode(env, k)
            wall += time.perf_counter() - start
            sim += record["time_s"]
        found[traffic] = {"episodes": episodes, "sim_seconds": sim, "wall_seconds": wall,
                          "realtime_factor": sim / wall,
                          "terminations": record["termination"]}
        found["obstacles"] = len(env.scenario.obstacles)
        if traffic == "replay":
            sc = env.scenario
            found["raw_mj_step_realtime_factor"] = raw_step_factor(
                env.physics, env.physics.replay, sc.start)
    return found


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", required=True, help="a folder of scenario files")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--method", default=None, help="benchmark's --method (default: its own)")
    p.add_argument("--scene", default=None, help="the scene to time alone (default: busiest)")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--json", default=None)
    ns = p.parse_args()
    begin(" ".join(["python", "benchmarks/scenario_set_speed.py", *sys.argv[1:]]))
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    record = {"set": set_run(ns.scenario, ns.workers, ns.method)}
    print(f"set: {record['set']['records']} records in {record['set']['wall_seconds']:.1f} s",
          flush=True)
    scene = Path(ns.scene) if ns.scene else busiest(Path(ns.scenario))
    record["scene"] = scene_speed(scene, ns.episodes)
    s = record["scene"]
    print(f"{s['file']} ({s['obstacles']} obstacles): replay {s['replay']['realtime_factor']:.0f}x,"
          f" reactive {s['reactive']['realtime_factor']:.0f}x, bare mj_step "
          f"{s['raw_mj_step_realtime_factor']:.0f}x real time")
    record["provenance"] = provenance()
    if ns.json:
        Path(ns.json).write_text(json.dumps(record, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
