"""Speed of CommonRoad scenario files, two versions of the code interleaved on one machine.

Each measurement is a fresh process that imports hrl_mujoco from one source tree
(``PYTHONPATH``) and, for one file: times reading it (``read_scenario``), building its MuJoCo
scene (``network_physics``; the first in the process, so with the car's tyre curves), and
constructing the env (reading again, a second scene); then, once more each, the scene's three
parts: the MJCF tree (meshes, markings, car, obstacles), its XML text and MuJoCo's compile;
steps the bare scene (``mj_step``, the obstacles at their start poses;
commonroad_study.raw_step_factor, wall seconds; and 4 s of it again in CPU seconds of the
process); then runs rule episodes (seeds 0, 1, ...) with the PID pair and times each in wall
and in CPU seconds (on a shared machine the CPU seconds leave out the time the process waited
for a core). The rounds alternate the order of the
versions (A B, B A, ...) so that a change of the machine's load falls on both. Measures and
prints (not a test); ``--json`` keeps every process's figures.

    OMP_NUM_THREADS=1 python benchmarks/commonroad_speed.py --old /tmp/cr_old \\
        [--files mjcf_scenes/commonroad/USA_US101-4_1_T-1.xml,...] [--rounds 3] [--episodes 3] \\
        [--json benchmarks/commonroad_speed.json]

``--old`` is a source tree of the code to compare with (e.g. ``git archive COMMIT | tar -x -C
/tmp/cr_old``); the new one is this checkout.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BARE_SECONDS = 4.0  # s simulated by the bare mj_step timed in CPU seconds
FILES = ("mjcf_scenes/commonroad/USA_US101-4_1_T-1.xml",
         "mjcf_scenes/commonroad/USA_US101-3_3_T-1.xml")


def measure(path: str, episodes: int) -> dict:
    """One process's figures for one file (run in the child)."""
    import warnings

    import mujoco

    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.commonroad.reader import read_scenario
    from hrl_mujoco.envs.config import ScenarioConfig
    from hrl_mujoco.sim.network_reduced import network_physics
    from hrl_mujoco.sim.road_network import NetworkSceneSpec, build_network_mjcf
    from hrl_mujoco.studies.commonroad_study import raw_step_factor, run_episode

    config = ScenarioConfig()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        sc = read_scenario(path)
        t1 = time.perf_counter()
        network_physics(NetworkSceneSpec(sc.lanelets, sc.obstacle_geometry(),
                                         config.vehicle.physics_dt,
                                         config.vehicle_params.car_spec()),
                        config.vehicle_params, config.control.control_period)
        t2 = time.perf_counter()
        env = CommonRoadEnv(scenario=path, config=config)
        t3 = time.perf_counter()
        spec = env.physics.spec
        root = build_network_mjcf(spec)
        t4 = time.perf_counter()
        xml, assets = root.to_xml_string(), root.get_assets()
        t5 = time.perf_counter()
        mujoco.MjModel.from_xml_string(xml, assets)
        t6 = time.perf_counter()
    raw = raw_step_factor(env.physics, env._replay_for(0), sc.start,
                          config.control.control_period)
    phys, st = env.physics, sc.start
    phys.reset(st.x, st.y, st.yaw, st.speed, st.yaw_rate, env._replay_for(0))
    n = round(BARE_SECONDS / phys.model.opt.timestep)
    c = time.process_time()
    mujoco.mj_step(phys.model, phys.data, nstep=n)
    raw_cpu = BARE_SECONDS / (time.process_time() - c)
    walls, cpus, sims, records = [], [], [], []
    for k in range(episodes):
        t, c = time.perf_counter(), time.process_time()
        record = run_episode(env, k)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        sims.append(record["time_s"])
        records.append({key: record[key] for key in ("termination", "time_s", "min_ttc_s",
                                                     "min_thw_s", "steps")})
    import hrl_mujoco

    return {"file": path, "package": str(Path(hrl_mujoco.__file__).parent),
            "obstacles": len(sc.obstacles), "read_seconds": t1 - t0,
            "scene_seconds": t2 - t1, "env_seconds": t3 - t2,
            "scene_parts_seconds": {"mjcf_tree": t4 - t3, "xml_text": t5 - t4,
                                    "compile": t6 - t5},
            "raw_mj_step_realtime_factor": raw, "raw_mj_step_cpu_realtime_factor": raw_cpu,
            "episode_wall_seconds": walls, "episode_cpu_seconds": cpus,
            "episode_sim_seconds": sims, "realtime_factor": sum(sims) / sum(walls),
            "cpu_realtime_factor": sum(sims) / sum(cpus),
            "records": records}


def child(tree: str, path: str, episodes: int) -> dict:
    env = {**os.environ, "PYTHONPATH": tree, "OMP_NUM_THREADS": "1"}
    here = str(Path(__file__).parent)
    code = (f"import json, sys; sys.path.insert(0, {here!r}); "
            f"from commonroad_speed import measure; print(json.dumps(measure({path!r}, {episodes})))")
    # Run from the tree itself: ``python -c`` puts the working folder first on sys.path.
    done = subprocess.run([sys.executable, "-c", code], env=env, cwd=tree, capture_output=True,
                          text=True, check=True)
    fig = json.loads(done.stdout.strip().splitlines()[-1])
    if Path(fig["package"]).resolve() != Path(tree, "hrl_mujoco").resolve():
        raise RuntimeError(f"the child imported {fig['package']}, not {tree}'s hrl_mujoco")
    del fig["package"]  # a path of this machine; the record names the tree by ``version``
    return fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="source tree of the code compared with")
    ap.add_argument("--files", default=",".join(FILES))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    trees = {"old": str(Path(a.old).resolve()), "new": str(ROOT)}
    runs = []
    for r in range(a.rounds):
        order = ("old", "new") if r % 2 == 0 else ("new", "old")
        for path in a.files.split(","):
            for name in order:
                fig = child(trees[name], str((ROOT / path).resolve()), a.episodes)
                fig["file"] = path
                fig.update(version=name, round=r)
                runs.append(fig)
                print(f"round {r} {name:3s} {Path(path).stem}: env {fig['realtime_factor']:.1f}x"
                      f" real time (CPU {fig['cpu_realtime_factor']:.1f}x), bare mj_step "
                      f"{fig['raw_mj_step_realtime_factor']:.1f}x (CPU "
                      f"{fig['raw_mj_step_cpu_realtime_factor']:.1f}x), "
                      f"read {fig['read_seconds']:.2f} s, scene {fig['scene_seconds']:.2f} s, "
                      f"env {fig['env_seconds']:.2f} s", flush=True)
    print("\nmedians over the rounds (env real-time factor by wall and by CPU seconds, the CPU "
          "one's share of bare mj_step's, read + scene seconds):")
    for path in a.files.split(","):
        for name in ("old", "new"):
            mine = [f for f in runs if f["file"] == path and f["version"] == name]
            rtf = statistics.median(f["realtime_factor"] for f in mine)
            cpu = statistics.median(f["cpu_realtime_factor"] for f in mine)
            share = statistics.median(f["cpu_realtime_factor"]
                                      / f["raw_mj_step_cpu_realtime_factor"] for f in mine)
            build = statistics.median(f["read_seconds"] + f["scene_seconds"] for f in mine)
            parts = {key: statistics.median(f["scene_parts_seconds"][key] for f in mine)
                     for key in ("mjcf_tree", "xml_text", "compile")}
            print(f"  {Path(path).stem:22s} {name:3s} {rtf:6.1f}x  CPU {cpu:6.1f}x  "
                  f"{share:.2f} of bare  "
                  f"{build:.2f} s (" + ", ".join(f"{k} {v:.3f}" for k, v in parts.items())
                  + ")")
    same = all(f["records"] == g["records"] for f in runs for g in runs
               if f["file"] == g["file"])
    print(f"episode records (termination, time, min TTC / THW, steps) equal across versions "
          f"and rounds: {same}")
    if a.json:
        Path(a.json).write_text(json.dumps({"command": " ".join(sys.argv), "runs": runs},
                                           indent=1) + "\n")


if __name__ == "__main__":
    main()
