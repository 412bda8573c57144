"""Every result file the command line writes says what made it: the provenance record."""

import json
import subprocess

import pytest

from hrl_mujoco.base.provenance import RECORDED, code_version, provenance
from hrl_mujoco.cli.main import main

KEYS = {"command", "code_version", "libraries", "machine", "wall_seconds", "cpu_seconds", "resumed",
        "scenario"}


def test_evaluate_json_records_the_command_versions_machine_and_every_set_value(tmp_path):
    out = tmp_path / "m.json"
    assert main(["evaluate", "--episodes", "1", "--set", "goal_distance=60", "--set",
                 "noise_std=0.05", "--scenario", "dense", "--json", str(out), "--quiet"]) == 0
    record = json.loads(out.read_text())["provenance"]
    assert set(record) == KEYS
    assert record["command"].startswith("hrl-mujoco evaluate --episodes 1 --set goal_distance=60")
    assert record["scenario"]["preset"] == "dense"
    assert record["scenario"]["set"] == {"goal_distance": 60, "noise_std": 0.05}
    assert record["scenario"]["vehicle"] == "default"
    assert set(record["libraries"]) == {*RECORDED, "python"}
    assert record["libraries"]["mujoco"] != "absent"
    assert record["machine"]["cpu_count"] >= 1
    assert record["machine"]["simd"] not in ("", "unknown")  # training curves follow it
    load = record["machine"]["load_average_1min"]
    assert set(load) == {"start", "end"} and all(v >= 0.0 for v in load.values())
    assert 0.0 < record["wall_seconds"] < 600.0
    # The episode's CPU time, at most every core's for the whole wall time.
    assert 0.0 < record["cpu_seconds"] <= record["wall_seconds"] * record["machine"]["cpu_count"]
    assert record["resumed"] is None


def test_a_scenario_file_is_recorded_as_a_file(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('base = "paper"\ngoal_distance = 70\n')
    out = tmp_path / "m.json"
    assert main(["evaluate", "--episodes", "1", "--scenario", str(spec), "--json", str(out),
                 "--quiet"]) == 0
    scenario = json.loads(out.read_text())["provenance"]["scenario"]
    assert scenario["file"] == str(spec) and "preset" not in scenario


def test_code_version_is_the_checkouts_git_describe_dirty_only_for_code():
    from hrl_mujoco.base.provenance import NOT_CODE

    described = subprocess.run(["git", "describe", "--always", "--abbrev=12"],
                               capture_output=True, text=True, check=False).stdout.strip()
    if described:
        code_changed = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", ".", *NOT_CODE],
                                      check=False).returncode != 0
        assert code_version() == "git " + described + ("-dirty" if code_changed else "")
        # A result file or a markdown page that differs from the commit is not code.
        listed = subprocess.run(["git", "ls-files", "results", "*.md"], capture_output=True,
                                text=True, check=False).stdout.split()
        excluded = subprocess.run(["git", "ls-files", "--", ".", *NOT_CODE],
                                  capture_output=True, text=True, check=False).stdout.split()
        assert listed and not set(listed) & set(excluded)
    assert provenance(resumed=True)["resumed"] is True


def test_a_grid_folder_keeps_what_made_it_and_a_rerun_is_not_refused_for_it(tmp_path, capsys):
    out = tmp_path / "grid"
    argv = ["table", "--out", str(out), "--methods", "slot-pid", "--report-only", "--quiet"]
    assert main(argv) == 2  # nothing finished yet; grid.json is written first
    grid = json.loads((out / "grid.json").read_text())
    assert grid["provenance"]["command"] == "hrl-mujoco " + " ".join(argv)
    assert grid["provenance"]["scenario"]["preset"] == "paper"
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no finished cells" in err and "other settings" not in err


@pytest.mark.slow
def test_training_records_provenance_and_whether_it_resumed(tmp_path, capsys):
    out = tmp_path / "run"
    small = ["--method", "hddqn-pid", "--warmup-episodes", "1", "--lstm-size", "8",
             "--hidden", "8", "--batch-size", "8", "--out", str(out), "--quiet",
             "--set", "goal_distance=60"]
    assert main(["train", "--episodes", "2", *small]) == 0
    first = json.loads((out / "config.json").read_text())["provenance"]
    assert first["resumed"] is False and first["scenario"]["set"] == {"goal_distance": 60}
    assert main(["train", "--episodes", "3", "--resume", *small]) == 0
    again = json.loads((out / "config.json").read_text())["provenance"]
    assert again["resumed"] is True and "--resume" in again["command"]
    printed = capsys.readouterr().out
    assert json.loads(printed[printed.rindex("{\n  \"out\""):])["provenance"]["resumed"] is True
