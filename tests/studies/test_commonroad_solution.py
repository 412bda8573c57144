"""Scoring CommonRoad scenario files as CommonRoad does: goals with only a time interval, the
driven trajectory as a solution file read back with commonroad-io, evaluate --solutions."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.cli import main
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.studies.commonroad_solution import write_solution

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
HIGHWAY = SET / "USA_US101-3_3_T-1.xml"


def _episode(path, **overrides) -> tuple[CommonRoadEnv, dict, int]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=path, **overrides)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(commonroad_rule(env))
        steps += 1
        if terminated or truncated:
            return env, info, steps


def test_a_goal_with_only_a_time_interval_is_reached_inside_it():
    # DEU_A9-3_1: goal time steps 0-30, dt 0.2 s: the first file step after the start counts.
    env, info, steps = _episode(SET / "DEU_A9-3_1_T-1.xml")
    assert env.scenario.dt == pytest.approx(0.2)
    assert (info["termination"], info["time_step"], steps) == ("goal", 1, 1)
    assert env.physics.time == pytest.approx(0.2)
    # FRA_Anglet-1_1: goal time steps 33-33 (dt 0.1 s): reached at step 33, not before.
    env, info, _ = _episode(SET / "FRA_Anglet-1_1_T-1.xml")
    assert (info["termination"], info["time_step"]) == ("goal", 33)
    assert env.physics.time == pytest.approx(3.3)
    assert [d.time_step for d in env.driven] == list(range(34))


def test_solution_file_read_back_with_commonroad_io_holds_the_driven_states(tmp_path):
    from commonroad.common.reader.file_reader_xml import XMLFileReader
    from commonroad.common.solution import CommonRoadSolutionReader, VehicleModel, VehicleType

    env, info, _ = _episode(HIGHWAY)
    assert info["termination"] == "goal" and info["time_step"] == 30
    path = write_solution(env, tmp_path / "solution.xml")
    solution = CommonRoadSolutionReader.open(str(path))
    assert solution.benchmark_id == "ST2:SA1:USA_US101-3_3_T-1:2018b"
    (pps,) = solution.planning_problem_solutions
    _, problems = XMLFileReader(HIGHWAY).open()
    problem = next(iter(problems.planning_problem_dict.values()))
    assert pps.planning_problem_id == problem.planning_problem_id == 396
    assert pps.vehicle_model == VehicleModel.ST and pps.vehicle_type == VehicleType.BMW_320i
    states = pps.trajectory.state_list
    assert [s.time_step for s in states] == list(range(31))
    # The first state is the planning problem's initial state.
    init = problem.initial_state
    np.testing.assert_allclose(states[0].position, init.position, atol=1e-9)
    assert states[0].orientation == pytest.approx(init.orientation, abs=1e-9)
    assert states[0].velocity == pytest.approx(init.velocity, abs=1e-9)
    # Every state is the episode's at that time step (the ego's MuJoCo state, file steps).
    for s, d in zip(states, env.driven, strict=True):
        np.testing.assert_allclose(s.position, [d.x, d.y], rtol=0, atol=1e-12)
        assert s.orientation == pytest.approx(d.yaw, abs=1e-12)
        assert s.velocity == pytest.approx(math.hypot(d.speed, d.lateral_speed), abs=1e-12)
        assert s.yaw_rate == pytest.approx(d.yaw_rate, abs=1e-12)
        assert s.steering_angle == pytest.approx(d.steer, abs=1e-12)
        assert s.slip_angle == pytest.approx(math.atan2(d.lateral_speed, d.speed), abs=1e-12)
    # The last state is where the episode ended (3.0 s: time step 30).
    end = env.physics.ego()
    np.testing.assert_allclose(states[-1].position, [end.x, end.y], atol=1e-12)
    moved = np.hypot(*(states[-1].position - states[0].position))
    assert 15.0 < moved < 30.0  # 3 s from 9.65 m/s, slowing behind the leader


def test_solution_vehicle_type_follows_the_preset(tmp_path):
    from commonroad.common.solution import CommonRoadSolutionReader, VehicleModel, VehicleType

    env, _, _ = _episode(SET / "DEU_A9-3_1_T-1.xml", vehicle="vw_vanagon")
    path = write_solution(env, tmp_path / "s.xml", model="KS")
    (pps,) = CommonRoadSolutionReader.open(str(path)).planning_problem_solutions
    assert pps.vehicle_type == VehicleType.VW_VANAGON
    assert pps.vehicle_model == VehicleModel.KS
    assert sorted(pps.trajectory.state_list[0].attributes) == [
        "orientation", "position", "steering_angle", "time_step", "velocity"]


def test_evaluate_writes_one_solution_per_episode(tmp_path, capsys):
    out, folder = tmp_path / "metrics.json", tmp_path / "solutions"
    assert main(["evaluate", "--scenario", str(HIGHWAY), "--episodes", "2", "--quiet",
                 "--json", str(out), "--solutions", str(folder)]) == 0
    metrics = json.loads(out.read_text())
    files = sorted(p.name for p in folder.iterdir())
    assert files == ["000_USA_US101-3_3_T-1_seed0.xml", "001_USA_US101-3_3_T-1_seed1.xml"]
    assert [r["solution_file"] for r in metrics["per_episode"]] == [str(folder / f)
                                                                   for f in files]
    assert metrics["feasibility"]["available"] in (True, False)
    if not metrics["feasibility"]["available"]:
        assert "commonroad_dc" in metrics["feasibility"]["reason"]
        assert all(r["feasible"] is None for r in metrics["per_episode"])


@pytest.mark.parametrize("case", ["file", "no_scenario"])
def test_bad_solutions_flag_exits_2_with_one_line(tmp_path, capsys, case):
    out = tmp_path / "metrics.json"
    if case == "file":
        target = tmp_path / "taken"
        target.write_text("")
        args = ["--scenario", str(HIGHWAY), "--solutions", str(target)]
        expect = "not a folder"
    else:
        args = ["--solutions", str(tmp_path / "sols")]
        expect = "--solutions needs --scenario"
    code = main(["evaluate", "--episodes", "1", "--quiet", "--json", str(out), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and expect in err[0]
    assert not out.exists() and not (tmp_path / "sols").exists()
