"""The command line: outputs, and one-line errors with a non-zero exit for bad input."""

import json
import subprocess
import sys

import pytest

from hrl_mujoco.cli import main

KEYS = {"success_rate", "collision_rate", "lane_invasion_rate", "total_average_reward",
        "episodes", "mean_episode_seconds", "wall_seconds"}


def test_evaluate_writes_the_metrics_json(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["evaluate", "--method", "slot-pid", "--episodes", "3", "--seed", "5",
                 "--json", str(out), "--quiet"]) == 0
    metrics = json.loads(out.read_text())
    assert KEYS <= set(metrics) and metrics["episodes"] == 3
    assert json.loads(capsys.readouterr().out) == metrics


@pytest.mark.parametrize("argv, fragment", [
    (["evaluate", "--episodes", "x"], "--episodes"),
    (["evaluate", "--episodes", "0"], "--episodes must be > 0"),
    (["evaluate", "--method", "magic"], "invalid choice: 'magic'"),
    (["evaluate", "--gains", "/no/such/gains.json"], "gains file not found"),
    (["evaluate", "--json", "/no/such/dir/m.json"], "does not exist"),
    (["teleport"], "invalid choice: 'teleport'"),
])
def test_bad_input_gives_one_line_and_exit_2(argv, fragment):
    proc = subprocess.run([sys.executable, "-m", "hrl_mujoco.cli", *argv], check=False,
                          capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in proc.stderr


def test_a_bad_gains_file_leaves_an_existing_json_untouched(tmp_path):
    out = tmp_path / "m.json"
    out.write_text('{"keep": true}')
    bad = tmp_path / "g.json"
    bad.write_text('{"longitudinal": {"kp": -1}, "lateral": {"kp": 1}}')
    assert main(["evaluate", "--gains", str(bad), "--json", str(out), "--quiet"]) == 2
    assert json.loads(out.read_text()) == {"keep": True}
