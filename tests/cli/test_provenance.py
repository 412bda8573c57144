"""Every result file the command line writes says what made it: the provenance record."""

import json
import subprocess

from hrl_mujoco.base.provenance import RECORDED, code_version, provenance
from hrl_mujoco.cli.main import main

KEYS = {"command", "code_version", "libraries", "machine", "wall_seconds", "resumed", "scenario"}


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
    assert 0.0 < record["wall_seconds"] < 600.0
    assert record["resumed"] is None


def test_a_scenario_file_is_recorded_as_a_file(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('base = "paper"\ngoal_distance = 70\n')
    out = tmp_path / "m.json"
    assert main(["evaluate", "--episodes", "1", "--scenario", str(spec), "--json", str(out),
                 "--quiet"]) == 0
    scenario = json.loads(out.read_text())["provenance"]["scenario"]
    assert scenario["file"] == str(spec) and "preset" not in scenario


def test_code_version_is_the_checkouts_git_describe():
    described = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                               capture_output=True, text=True).stdout.strip()
    if described:
        assert code_version() == "git " + described
    assert provenance(resumed=True)["resumed"] is True
