"""The fidelity ladder on CommonRoad scenario files: every file of a folder driven by the rule
(and by trained agents) on MuJoCo and on CommonRoad's ST and KS models, with a table, a video
of each file and the replay's check against the file.

``ladder_study(folder, out, ...)`` writes into ``out``:

- ``table.md``, ``table.csv``, ``results.json``: per file, method and model the goal,
  collision, off-road and loss-of-control rates [%], the mean time to the goal [s] (goal
  episodes), the mean RMS longitudinal jerk [m/s^3], the smallest TTC and THW [s] over the
  episodes (empty where no leader was met) and the episodes; ``results.json`` also every
  episode's record (CommonRoadEnv.episode_record) and the replay check;
- ``videos/<scenario id>.mp4``: the rule's episode on MuJoCo (``camera``, following the ego);
- the replay check (``replay_check``): for one highway file, obstacles' poses in the MuJoCo
  scene against the file's recorded states (read again with commonroad-io, not through the
  env's reader) at three of its time steps, and every model's ego start state against the
  planning problem's initial state.

Episode k of a file uses seed ``seed + k``; the seed draws the file only, so on one file
every episode of a deterministic policy is the same.
"""

from __future__ import annotations

import csv
import io
import math
import os
import platform
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hrl_mujoco.envs.commonroad.env import OBS_SIZE, CommonRoadEnv
from hrl_mujoco.envs.commonroad.reader import read_scenario, scenario_files
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.commonroad_study import run_episode

MODELS = ("mujoco", "single_track", "kinematic")
RULE = "commonroad-rule"
REPLAY_STEPS = (0, 10, 25)  # the file's time steps of the replay check
COLUMNS = ("scenario_id", "method", "dynamics", "episodes", "goal_pct", "collision_pct",
           "off_road_pct", "loss_of_control_pct", "time_to_goal_s", "rms_jerk", "min_ttc_s",
           "min_thw_s")
HEADERS = ("file", "method", "model", "episodes", "goal %", "collision %", "off-road %",
           "loss of control %", "time to goal [s]", "RMS jerk [m/s^3]", "min TTC [s]",
           "min THW [s]")


class Policy:
    """A method of the study: its label and its agent (None: the CommonRoad rule; else a
    greedy policy of CommonRoad-v0's observation, ``agent(obs)``, ``agent.reset()``)."""

    def __init__(self, label: str, agent: Any = None):
        self.label, self.agent = label, agent


def rule_policy() -> Policy:
    return Policy(RULE)


def checkpoint_policy(path: str) -> Policy:
    """A trained run folder acting greedily on CommonRoad-v0's observation (its checkpoint
    must take OBS_SIZE values: a lane-change agent's 14 are refused, one line)."""
    from hrl_mujoco.agent.greedy import load_checkpoint_policy

    policy = load_checkpoint_policy(path, obs_size=OBS_SIZE)
    return Policy(f"{policy.method} ({Path(path).name})", policy)


def run_policy_episode(env: CommonRoadEnv, policy: Policy, seed: int) -> dict[str, Any]:
    """One episode; its record (CommonRoadEnv.episode_record) and step count."""
    return run_episode(env, seed, policy.agent)


def _quiet_env(path: Path, config: ScenarioConfig, **kwargs: Any) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the ignored elements: listed in results.json
        return CommonRoadEnv(scenario=path, config=config, **kwargs)


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """A table row's figures from episode records."""
    n = len(records)
    ends = [r["termination"] for r in records]
    goal_times = [r["time_s"] for r in records if r["termination"] == "goal"]
    ttc = [r["min_ttc_s"] for r in records if r["min_ttc_s"] is not None]
    thw = [r["min_thw_s"] for r in records if r["min_thw_s"] is not None]
    return {"episodes": n,
            "goal_pct": 100.0 * ends.count("goal") / n,
            "collision_pct": 100.0 * ends.count("collision") / n,
            "off_road_pct": 100.0 * ends.count("off_road") / n,
            "loss_of_control_pct": 100.0 * ends.count("loss_of_control") / n,
            "time_to_goal_s": sum(goal_times) / len(goal_times) if goal_times else None,
            "rms_jerk": sum(r["rms_jerk"] for r in records) / n,
            "min_ttc_s": min(ttc) if ttc else None,
            "min_thw_s": min(thw) if thw else None}


def _cell(value: Any, digits: int = 2) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def table_markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(HEADERS) + " |", "|" + " --- |" * len(HEADERS)]
    for row in rows:
        cells = [_cell(row[c], 1 if c.endswith("_pct") else 2) for c in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        writer.writerow(["" if row[c] is None else (f"{row[c]:.6g}" if isinstance(row[c], float)
                                                     else row[c]) for c in COLUMNS])
    return buffer.getvalue()


def _file_states(path: Path):
    """The file's scenario and first planning problem as commonroad-io reads them."""
    from commonroad.common.reader.file_reader_xml import XMLFileReader

    scenario, problems = XMLFileReader(str(path)).open()
    return scenario, next(iter(problems.planning_problem_dict.values()))


def replay_check(path: Path, config: ScenarioConfig,
                 steps: tuple[int, ...] = REPLAY_STEPS) -> dict[str, Any]:
    """The MuJoCo scene's obstacles against the file's recorded states at ``steps`` (time
    steps from the planning problem's initial one): one obstacle present at all of them in
    full, and the largest difference over every obstacle present; each model's ego start
    state against the planning problem's initial state."""
    scenario, problem = _file_states(path)
    env = _quiet_env(path, config.replace(dynamics="mujoco"))
    env.reset(seed=0)
    phys = env.physics
    t0 = env.scenario.start.time_step
    per_step = round(env.scenario.dt / config.vehicle.physics_dt)
    ids = [o.id for o in env.scenario.obstacles]
    poses: dict[int, list[dict[str, Any]]] = {}
    worst = {"position_m": 0.0, "orientation_rad": 0.0}
    compared = 0
    for step in steps:
        phys.step(step * per_step - phys.step_index)
        for k, oid in enumerate(ids):
            state = scenario.obstacle_by_id(oid).state_at_time(t0 + step)
            if state is None:
                continue
            x, y, yaw = phys.obstacle_pose(k)
            fx, fy, fyaw = (float(state.position[0]), float(state.position[1]),
                            float(state.orientation))
            dpos = math.hypot(x - fx, y - fy)
            dyaw = abs(math.remainder(yaw - fyaw, 2.0 * math.pi))
            worst["position_m"] = max(worst["position_m"], dpos)
            worst["orientation_rad"] = max(worst["orientation_rad"], dyaw)
            compared += 1
            poses.setdefault(oid, []).append(
                {"time_step": t0 + step, "mujoco": {"x": x, "y": y, "yaw": yaw},
                 "file": {"x": fx, "y": fy, "yaw": fyaw}, "position_error_m": dpos,
                 "orientation_error_rad": dyaw})
    shown = next((oid for oid in ids if len(poses.get(oid, [])) == len(steps)), None)
    init = problem.initial_state
    planned = {"x": float(init.position[0]), "y": float(init.position[1]),
               "yaw": float(init.orientation), "speed": float(init.velocity),
               "yaw_rate": float(getattr(init, "yaw_rate", 0.0) or 0.0),
               "time_step": int(init.time_step)}
    starts = {}
    for dynamics in MODELS:
        model_env = env if dynamics == "mujoco" else _quiet_env(path, config.replace(
            dynamics=dynamics))
        model_env.reset(seed=0)
        ego = model_env.physics.ego()
        starts[dynamics] = {"x": ego.x, "y": ego.y, "yaw": ego.yaw, "speed": ego.speed,
                            "yaw_rate": ego.yaw_rate, "time_step": model_env.time_step()}
    return {"scenario_id": env.scenario.scenario_id, "file": str(path),
            "time_steps": [t0 + s for s in steps], "obstacle_id": shown,
            "obstacle": poses.get(shown, []), "obstacle_states_compared": compared,
            "largest_error": worst, "planning_problem_initial_state": planned,
            "ego_start": starts}


def render_file(path: Path, video: Path, config: ScenarioConfig, policy: Policy, *,
                camera: str, width: int, height: int, seed: int) -> dict[str, Any]:
    """One episode of ``policy`` on ``path`` rendered into ``video`` (MP4)."""
    from hrl_mujoco.base.files import write_atomic
    from hrl_mujoco.eval.video import encode_mp4

    env = _quiet_env(path, config, render_mode="rgb_array_list", camera=camera, width=width,
                     height=height)
    record = run_policy_episode(env, policy, seed)
    frames = env.render()
    env.close()
    fps = env.metadata["render_fps"]
    video.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(video, lambda tmp: encode_mp4(tmp, frames, fps))
    return {"video": video.name, "frames": len(frames), "fps": fps,
            "bytes": video.stat().st_size, "termination": record["termination"],
            "time_s": record["time_s"]}


def ladder_study(folder: str | Path | list, out: str | Path, *,
                 models: tuple[str, ...] = MODELS, episodes: int = 1, seed: int = 0,
                 config: ScenarioConfig | None = None, checkpoints: tuple[str, ...] = (),
                 videos: bool = True, camera: str = "chase", width: int = 480,
                 height: int = 360, progress: Callable[[str], None] | None = None,
                 replay_file: str | Path | None = None, command: str | None = None
                 ) -> dict[str, Any]:
    """The study (see the module's docstring); returns what results.json holds. Bad input
    (a bad file, a checkpoint that does not take CommonRoad-v0's observation, an unknown
    model) raises before anything is written."""
    from hrl_mujoco.base.files import write_json, write_text

    if episodes <= 0:
        raise ValueError(f"episodes must be > 0, got {episodes}")
    bad = [m for m in models if m not in MODELS]
    if bad or not models:
        raise ValueError(f"unknown model {bad[0] if bad else '(none)'}: choose from "
                         f"{', '.join(MODELS)}")
    config = config or ScenarioConfig()
    files = scenario_files(folder)
    scenarios = {p: read_scenario(p) for p in files}  # bad files: one error, nothing written
    policies = [rule_policy(), *(checkpoint_policy(c) for c in checkpoints)]
    say = progress or (lambda text: None)
    out = Path(out)
    highway = (Path(replay_file) if replay_file is not None
               else next((p for p in files if "US101" in p.name), None))
    start = time.perf_counter()
    rows, episodes_out = [], []
    for path in files:
        sc = scenarios[path]
        for policy in policies:
            for dynamics in models:
                env = _quiet_env(path, config.replace(dynamics=dynamics))
                t = time.perf_counter()
                records = [run_policy_episode(env, policy, seed + k) for k in range(episodes)]
                wall = time.perf_counter() - t
                row = {"scenario_id": sc.scenario_id, "method": policy.label,
                       "dynamics": dynamics, **summarise(records), "wall_seconds": wall}
                rows.append(row)
                episodes_out.append({"scenario_id": sc.scenario_id, "method": policy.label,
                                     "dynamics": dynamics, "records": records})
                say(f"{sc.scenario_id} {policy.label} {dynamics}: "
                    f"{records[0]['termination']} at {records[0]['time_s']:.2f} s "
                    f"({wall:.1f} s)")
    check = replay_check(highway, config) if highway is not None else None
    rendered = []
    if videos:
        for path in files:
            video = out / "videos" / f"{scenarios[path].scenario_id}.mp4"
            rendered.append({"scenario_id": scenarios[path].scenario_id, **render_file(
                path, video, config.replace(dynamics="mujoco"), policies[0], camera=camera,
                width=width, height=height, seed=seed)})
            say(f"{video}: {rendered[-1]['bytes'] / 1e6:.2f} MB")
    result = {"command": command,
              "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                          "python": platform.python_version()},
              "files": [str(p) for p in files], "models": list(models),
              "methods": [p.label for p in policies], "checkpoints": list(checkpoints),
              "episodes_per_file": episodes, "seed": seed, "vehicle": config.vehicle.name,
              "scenario_fields": config.overrides(),
              "ignored_elements": {scenarios[p].scenario_id: scenarios[p].ignored
                                   for p in files if scenarios[p].ignored},
              "rows": rows, "replay_check": check,
              "videos": {"camera": camera, "width": width, "height": height,
                         "dynamics": "mujoco", "method": policies[0].label,
                         "files": rendered},
              "wall_seconds": time.perf_counter() - start, "episodes": episodes_out}
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "table.md", table_markdown(rows))
    write_text(out / "table.csv", table_csv(rows))
    write_json(out / "results.json", result)
    return result
