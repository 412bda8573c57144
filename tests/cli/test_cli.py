"""The command line: outputs, help a newcomer can read, and one-line errors with exit 2."""

import json
import subprocess
import sys

import pytest

from hrl_mujoco import __version__
from hrl_mujoco.cli.main import build_parser, main

KEYS = {"success_rate", "collision_rate", "lane_invasion_rate", "total_average_reward",
        "episodes", "mean_episode_seconds", "wall_seconds"}


def test_evaluate_writes_the_metrics_json_and_prints_one_line(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert main(["evaluate", "--method", "slot-pid", "--episodes", "3", "--seed", "5",
                 "--json", str(out), "--quiet"]) == 0
    metrics = json.loads(out.read_text())
    assert KEYS <= set(metrics) and metrics["episodes"] == 3
    line = capsys.readouterr().out
    assert line.count("\n") == 1 and line.startswith(
        f"slot-pid: success {metrics['success_rate']:.1f}%, collision "
        f"{metrics['collision_rate']:.1f}%, lane invasion {metrics['lane_invasion_rate']:.1f}%")
    assert "over 3 episodes (seeds 5-7, noise_std 0)" in line and str(out) in line
    assert main(["evaluate", "--method", "slot-pid", "--episodes", "3", "--seed", "5",
                 "--json", "--quiet"]) == 0  # the flag alone: the JSON on stdout
    printed = json.loads(capsys.readouterr().out)
    assert {k: printed[k] for k in KEYS - {"wall_seconds"}} == {
        k: metrics[k] for k in KEYS - {"wall_seconds"}}


@pytest.mark.parametrize("argv, fragment", [
    (["evaluate", "--episodes", "x"], "--episodes"),
    (["evaluate", "--episodes", "0"], "--episodes must be > 0"),
    (["evaluate", "--num-envs", "0"], "--num-envs must be > 0"),
    (["evaluate", "--method", "magic"], "--method magic: on the lane change"),
    (["evaluate", "--gains", "/no/such/gains.json"], "gains file not found"),
    (["evaluate", "--json", "/no/such/dir/m.json"], "does not exist"),
    (["evaluate", "--checkpoint", "/no/such/run"], "checkpoint not found"),
    (["render"], "the following arguments are required: --out"),
    (["table", "--methods", "slot-pid"], "the following arguments are required: --out"),
    (["teleport"], "invalid choice: 'teleport'"),
])
def test_bad_input_gives_one_line_and_exit_2(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in err


@pytest.mark.slow
def test_the_installed_entry_point_exits_2_without_a_traceback():
    proc = subprocess.run([sys.executable, "-m", "hrl_mujoco.cli", "evaluate", "--episodes",
                           "0"], check=False, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "hrl-mujoco: error: --episodes must be > 0, got 0"


def test_a_bad_gains_file_leaves_an_existing_json_untouched(tmp_path):
    out = tmp_path / "m.json"
    out.write_text('{"keep": true}')
    bad = tmp_path / "g.json"
    bad.write_text('{"longitudinal": {"kp": -1}, "lateral": {"kp": 1}}')
    assert main(["evaluate", "--gains", str(bad), "--json", str(out), "--quiet"]) == 2
    assert json.loads(out.read_text()) == {"keep": True}


def test_bare_command_lists_every_verb_with_one_line(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    verbs = [line.split()[0] for line in out.splitlines() if line.startswith("  ")]
    assert verbs == ["pipeline", "train", "evaluate", "render", "tune-pid", "table", "sweep",
                     "transfer", "bench", "vehicle-check", "report",
                     "scenario-study", "benchmark"]


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"hrl-mujoco {__version__}"


def help_text(verb: str) -> str:
    sub = next(a for a in build_parser()._actions if a.dest == "verb")
    return sub.choices[verb].format_help()


def test_help_shows_required_flags_as_required_and_real_values():
    text = help_text("render")
    usage = " ".join(text.split("\n\n")[0].split())  # the wrapping does not matter
    assert "--out OUT" in usage and "[--out OUT]" not in usage
    assert "(default: None)" not in text and "(default: chase)" in text
    assert "(default: 640)" in text and text.count("(default: 640)") == 1
    train = help_text("train")
    assert "noise_std 0.25" in " ".join(train.split()) and "cli.NOISE_STD" not in train


def test_a_recorded_command_names_paths_inside_the_working_directory_relatively(
        tmp_path, monkeypatch):
    import importlib

    recording = importlib.import_module("hrl_mujoco.cli.recording")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(recording, "_argv", ["table", "--out", str(tmp_path / "grid"),
                                             "--seeds", "2", "--report-only"])
    assert recording.recorded_command() == "hrl-mujoco table --out grid --seeds 2"
