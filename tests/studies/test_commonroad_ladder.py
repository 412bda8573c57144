"""The fidelity ladder on scenario files (hrl_mujoco/studies/commonroad_ladder.py and
``hrl-mujoco scenario-study``): the table, the replay check against the file, bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.envs.commonroad.observation import OBS_SIZE
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.commonroad_ladder import (
    COLUMNS,
    ladder_study,
    replay_check,
    summarise,
    table_markdown,
)

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
HIGHWAY = SET / "USA_US101-3_3_T-1.xml"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"


def test_summary_of_episode_records():
    records = [
        {"termination": "goal", "time_s": 3.0, "rms_jerk": 1.0, "min_ttc_s": 2.0, "min_thw_s": 1.5},
        {"termination": "collision", "time_s": 1.0, "rms_jerk": 3.0, "min_ttc_s": 0.5,
         "min_thw_s": None},
        {"termination": "goal", "time_s": 5.0, "rms_jerk": 2.0, "min_ttc_s": None, "min_thw_s": 0.9},
        {"termination": "off_road", "time_s": 2.0, "rms_jerk": 2.0, "min_ttc_s": None,
         "min_thw_s": None}]
    row = summarise(records)
    assert row == {"episodes": 4, "goal_pct": 50.0, "collision_pct": 25.0, "off_road_pct": 25.0,
                   "loss_of_control_pct": 0.0, "time_to_goal_s": 4.0, "rms_jerk": 2.0,
                   "min_ttc_s": 0.5, "min_thw_s": 0.9}
    none = summarise([{"termination": "timeout", "time_s": 4.0, "rms_jerk": 0.0,
                       "min_ttc_s": None, "min_thw_s": None}])
    assert none["time_to_goal_s"] is None and none["min_ttc_s"] is None
    text = table_markdown([{"scenario_id": "X", "method": "m", "dynamics": "kinematic", **row}])
    assert "| X | m | kinematic | 4 | 50.0 | 25.0 | 25.0 | 0.0 | 4.00 | 2.00 | 0.50 | 0.90 |" in text


def test_replay_check_on_a_highway_file_matches_the_recorded_states_and_the_start():
    check = replay_check(HIGHWAY, ScenarioConfig())
    assert check["scenario_id"] == "USA_US101-3_3_T-1"
    assert check["time_steps"] == [0, 10, 25]
    assert check["obstacle_id"] == 363
    expected = [(20.3796, -18.5216, -0.7727), (27.2806, -24.9738, -0.7099),
                (35.0904, -31.2906, -0.6265)]  # the file's states of obstacle 363
    for entry, (x, y, yaw) in zip(check["obstacle"], expected):
        assert (entry["file"]["x"], entry["file"]["y"], entry["file"]["yaw"]) == (x, y, yaw)
        assert entry["mujoco"]["x"] == pytest.approx(x, abs=1e-9)
        assert entry["mujoco"]["y"] == pytest.approx(y, abs=1e-9)
        assert entry["mujoco"]["yaw"] == pytest.approx(yaw, abs=1e-9)
    assert check["obstacle_states_compared"] >= 30
    assert check["largest_error"]["position_m"] < 1e-9
    assert check["largest_error"]["orientation_rad"] < 1e-9
    plan = check["planning_problem_initial_state"]
    assert (plan["x"], plan["y"], plan["yaw"], plan["speed"]) == (0.0, 0.0, -0.72, 9.65)
    for model in ("mujoco", "single_track", "kinematic"):
        start = check["ego_start"][model]
        for key in ("x", "y", "yaw", "speed", "time_step"):
            assert start[key] == pytest.approx(plan[key], abs=1e-9), (model, key)


def test_study_writes_the_table_for_every_file_and_model(tmp_path):
    files = [str(SIMPLE), str(HIGHWAY)]
    out = tmp_path / "study"
    result = ladder_study(files, out, videos=False)
    rows = result["rows"]
    assert [(r["scenario_id"], r["dynamics"]) for r in rows] == [
        (sid, m) for sid in ("ZAM_Tutorial-1_1_T-1", "USA_US101-3_3_T-1")
        for m in ("mujoco", "single_track", "kinematic")]
    # The rule reaches both goals on every model: the tutorial's at 3.5 s, US101-3_3's at 3.0 s.
    for r in rows:
        assert r["goal_pct"] == 100.0 and r["episodes"] == 1
        assert r["time_to_goal_s"] == pytest.approx(3.5 if r["scenario_id"].startswith("ZAM")
                                                    else 3.0, abs=1e-6)
    with open(out / "table.csv") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 6 and tuple(table[0]) == COLUMNS
    assert (out / "table.md").read_text().count("\n") == 8
    saved = json.loads((out / "results.json").read_text())
    assert saved["replay_check"]["scenario_id"] == "USA_US101-3_3_T-1"
    assert saved["models"] == ["mujoco", "single_track", "kinematic"]
    assert len(saved["episodes"]) == 6 and saved["videos"]["files"] == []
    us101 = [r for r in rows if r["scenario_id"].startswith("USA")]
    assert all(math.isfinite(r["min_ttc_s"]) and r["min_thw_s"] > 0 for r in us101)


@pytest.mark.parametrize("argv, message", [
    (["--dynamics", "mujoco,bogus"], "unknown model 'bogus'"),
    (["--scenario", "missing.xml"], "missing.xml"),
    (["--checkpoint", "no_such_run"], "checkpoint not found"),
    (["--episodes", "0"], "--episodes must be > 0"),
    (["--set", "dynamics=kinematic"], "--dynamics"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv, message):
    out = tmp_path / "study"
    assert main(["scenario-study", "--out", str(out), "--no-videos", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not out.exists()


def test_a_lane_change_checkpoint_is_refused_by_its_observation_size(tmp_path, capsys):
    from hrl_mujoco.agent.checkpoint import FILENAME, FORMAT, VERSION, save_checkpoint

    run = tmp_path / "run"
    run.mkdir()
    # The header load_checkpoint checks first: a lane-change agent takes 14 values.
    save_checkpoint(run / FILENAME, {"format": FORMAT, "version": VERSION,
                                     "method": "hddqn-pid-lstm", "obs_size": 14})
    out = tmp_path / "study"
    assert main(["scenario-study", "--out", str(out), "--no-videos", "--scenario", str(SIMPLE),
                 "--checkpoint", str(run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "size 14" in err[0] and f"gives {OBS_SIZE}" in err[0]
    assert not out.exists()


def test_study_takes_a_folder_and_a_file_added_there_joins_it(tmp_path):
    import shutil

    folder = tmp_path / "set"
    folder.mkdir()
    shutil.copy(SIMPLE, folder / SIMPLE.name)
    first = ladder_study(folder, tmp_path / "a", models=("kinematic",), videos=False)
    assert [r["scenario_id"] for r in first["rows"]] == ["ZAM_Tutorial-1_1_T-1"]
    assert first["replay_check"] is None  # no US101 file in the folder
    shutil.copy(HIGHWAY, folder / HIGHWAY.name)
    second = ladder_study(folder, tmp_path / "b", models=("kinematic",), videos=False)
    assert [r["scenario_id"] for r in second["rows"]] == ["USA_US101-3_3_T-1",
                                                          "ZAM_Tutorial-1_1_T-1"]
    assert second["rows"][1] | {"wall_seconds": 0} == first["rows"][0] | {"wall_seconds": 0}
