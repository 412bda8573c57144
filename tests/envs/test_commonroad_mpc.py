"""The CommonRoad env with the MPC tracker (the config's controller='mpc') and the lateral
tracking figures of its episodes."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.cli.main import main
from hrl_mujoco.controllers.curved_path import FrenetPath
from hrl_mujoco.controllers.mpc import MPCTracker
from hrl_mujoco.controllers.tracking import WaypointTracker
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv, smooth_heading
from hrl_mujoco.envs.commonroad.lanes import Polyline

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"


def _episode(env: CommonRoadEnv) -> dict:
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, _ = env.step(commonroad_rule(env))
        if terminated or truncated:
            return env.episode_record()


def test_controller_mpc_tracks_the_lane_with_the_mpc():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=SIMPLE, controller="mpc")
        pid = CommonRoadEnv(scenario=SIMPLE)
    record = _episode(env)
    assert isinstance(env.tracker, MPCTracker) and isinstance(env.tracker.path, FrenetPath)
    pid.reset(seed=0)
    assert isinstance(pid.tracker, WaypointTracker)
    assert record["controller"] == "mpc" and record["termination"] == "goal"
    assert record["mpc_fallbacks"] == 0
    # One solve per 0.1 s sample period while driving.
    assert abs(record["mpc_solves"] - record["time_s"] / env.config.mpc.sample_period) <= 2
    assert len(record["mpc_solve_ms"]) == record["mpc_solves"]
    assert record["peak_path_error_m"] < 0.05
    # The predicted path is drawn in the file's coordinates: it starts where the ego was at
    # the last solve, at most one sample period back.
    ego = env.physics.ego()
    world = env._predicted_world()
    assert world.shape == (env.config.mpc_steps + 1, 2)
    back = math.hypot(world[0, 0] - ego.x, world[0, 1] - ego.y)
    assert back <= ego.speed * env.config.mpc.sample_period + 0.05
    again = _episode(env)  # same seed, same episode
    assert again["time_s"] == record["time_s"] and again["rms_jerk"] == record["rms_jerk"]


def test_smooth_heading_is_linear_between_segment_midpoints():
    # Two segments of 2 m, the second turned 0.1 rad left: midpoints at s = 1 and 3.
    line = Polyline(np.array([[0.0, 0.0], [2.0, 0.0], [2.0 + 2.0 * math.cos(0.1),
                                                       2.0 * math.sin(0.1)]]))
    assert smooth_heading(line, 0.5) == 0.0
    assert math.isclose(smooth_heading(line, 2.0), 0.05, abs_tol=1e-12)
    assert math.isclose(smooth_heading(line, 2.5), 0.075, abs_tol=1e-12)
    assert math.isclose(smooth_heading(line, 3.5), 0.1, abs_tol=1e-12)


def test_evaluate_scenario_with_controller_mpc_reports_solve_times(tmp_path, capsys):
    out = tmp_path / "mpc.json"
    assert main(["evaluate", "--scenario", str(SIMPLE), "--controller", "mpc", "--episodes",
                 "1", "--quiet", "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())
    assert metrics["controller"] == "mpc" and metrics["goal_rate"] == 100.0
    assert metrics["mpc_solves"] == metrics["per_episode"][0]["mpc_solves"] > 0
    assert 0 < metrics["mpc_solve_ms_p50"] <= metrics["mpc_solve_ms_p95"] \
        <= metrics["mpc_solve_ms_max"]
    assert "mpc_solve_ms" not in metrics["per_episode"][0]  # pooled, not per record
    assert metrics["peak_path_error_m"] == metrics["per_episode"][0]["peak_path_error_m"]
