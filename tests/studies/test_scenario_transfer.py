"""``hrl-mujoco transfer --scenarios FILE.xml``: the matrix on CommonRoad scenario files (its
units, rows and keys, resumption, bad input), and the lane-change matrix's figures as main's
code gave them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.studies import transfer

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
TUTORIAL = SET / "ZAM_Tutorial-1_1_T-1.xml"
US101 = SET / "USA_US101-3_3_T-1.xml"
ARGS = ["--dynamics", "kinematic", "--evaluate-on", "kinematic,single_track", "--seeds", "2",
        "--episodes", "4", "--eval-episodes", "1", "--workers", "1", "--quiet"]
GOAL_COLUMNS = ["goal_rate_mean", "goal_rate_lo", "goal_rate_hi"]


@pytest.fixture
def in_process(monkeypatch):
    """The runner's units run in this process, one after the other (what the pool runs)."""
    ran = []

    def run_units(units, fn, *args, **kwargs):
        ran.extend(u.name for u in units if not u.done.exists())
        return [fn(*u.args) for u in units]

    monkeypatch.setattr(transfer, "run_units", run_units)
    return ran


def _csv(folder: Path) -> list[dict[str, str]]:
    head, *rows = (folder / "transfer.csv").read_text().splitlines()
    return [dict(zip(head.split(","), r.split(","))) for r in rows]


def test_the_rule_matrix_on_a_file_has_its_rows_and_keys_and_resumes_to_the_same(
        tmp_path, in_process):
    out = tmp_path / "t"
    args = ["transfer", "--scenario", str(TUTORIAL), "--methods", "commonroad-rule", *ARGS,
            "--out", str(out)]
    assert main(args) == 0
    assert in_process == ["commonroad-rule__ZAM_Tutorial-1_1_T-1__rule__seed0",
                          "commonroad-rule__ZAM_Tutorial-1_1_T-1__rule__seed1"]
    rows = _csv(out)
    assert [(r["method"], r["trained_on"], r["evaluated_on"], r["seeds"]) for r in rows] == [
        ("commonroad-rule", "-", "kinematic", "2"), ("commonroad-rule", "-", "single_track", "2")]
    assert list(rows[0])[5:] == [f"{k}_{s}" for k in ("goal_rate", "collision_rate",
                                                       "off_road_rate", "loss_of_control_rate",
                                                       "mean_rms_jerk")
                                 for s in ("mean", "lo", "hi")]
    # The rule reaches the tutorial's goal on both models (docs/commonroad.md: at 3.5 s).
    assert all([r[c] for c in GOAL_COLUMNS] == ["100", "100", "100"] for r in rows)
    cells = json.loads((out / "cells.json").read_text())
    for unit in cells["units"]:
        assert set(unit["evaluations"]) == {"kinematic", "single_track"}
        for model, m in unit["evaluations"].items():
            assert m["dynamics"] == model and m["episodes"] == 1
            assert m["seed"] == unit["unit"]["seed"]  # eval-seed 0 + s * 1 episode
            assert m["per_episode"][0]["scenario_id"] == "ZAM_Tutorial-1_1_T-1"
            assert m["per_episode"][0]["termination"] == "goal"
    for name in ("transfer.md", "heatmaps/ZAM_Tutorial-1_1_T-1_goal_rate.png",
                 "heatmaps/ZAM_Tutorial-1_1_T-1_loss_of_control_rate.png"):
        assert (out / name).exists(), name
    assert "ZAM_Tutorial-1_1_T-1 (" in (out / "transfer.md").read_text()
    saved = json.loads((out / "transfer.json").read_text())
    assert saved["files"] == [str(TUTORIAL)] and saved["scenario_ids"] == ["ZAM_Tutorial-1_1_T-1"]
    assert saved["provenance"]["scenario"]["files"] == [str(TUTORIAL)]
    matrix = (out / "transfer.csv").read_bytes()
    (out / "transfer.csv").unlink()
    kept = out / "cells" / in_process[0] / "cell.json"
    stamp = kept.stat().st_mtime_ns
    (out / "cells" / in_process[1] / "cell.json").unlink()
    assert main(args) == 0  # the kept cell is read, the missing one computed again
    assert in_process[2:] == in_process[1:2] and kept.stat().st_mtime_ns == stamp
    assert (out / "transfer.csv").read_bytes() == matrix


def test_other_settings_in_the_same_folder_are_refused(tmp_path, in_process, capsys):
    out = tmp_path / "t"
    base = ["transfer", "--methods", "commonroad-rule", *ARGS, "--out", str(out)]
    assert main([*base, "--scenarios", str(TUTORIAL)]) == 0
    capsys.readouterr()
    assert main([*base, "--scenarios", f"{TUTORIAL},{US101}"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "holds a transfer run with other settings" in err


@pytest.mark.parametrize("extra,fragment", [
    (["--methods", "hddqn"], ("--methods hddqn cannot train on scenario files: it drives "
                             "direct-control primitives")),
    (["--methods", "commonroad-rule,hddqn-mpc-lstm"], "--methods hddqn-mpc-lstm cannot train"),
    (["--methods", "slot-pid"], ("--methods: unknown name 'slot-pid' on scenario files (known: "
                                "commonroad-rule, hddqn-pid-lstm, hddqn-pid, ddqn-pid)")),
    (["--methods", "hddqn-pid", "--controller", "mpc"], ("scenario files are driven by "
                                                        "PID-tracked waypoints")),
    (["--dynamics", "kinematic,bullet"], "unknown name 'bullet'"),
    (["--set", "dynamics=kinematic"], "--set dynamics=...: use --dynamics (or --evaluate-on)"),
])
def test_what_cannot_run_on_files_is_refused_in_one_line_before_anything_is_written(
        tmp_path, capsys, extra, fragment):
    out = tmp_path / "t"
    code = main(["transfer", "--scenarios", str(TUTORIAL), *ARGS, *extra, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and fragment in err, err
    assert not out.exists()


def test_a_missing_file_is_named_in_one_line_and_nothing_is_written(tmp_path, capsys):
    out = tmp_path / "t"
    missing = tmp_path / "nowhere.xml"
    code = main(["transfer", "--scenarios", f"{TUTORIAL},{missing}", *ARGS, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "nowhere.xml" in err, err
    assert not out.exists()


def test_units_are_planned_per_training_model_and_the_rule_once():
    from hrl_mujoco.studies.scenario_transfer import (
        ScenarioTransferSettings,
        files_label,
        plan_scenario_units,
    )

    settings = ScenarioTransferSettings(files=(str(TUTORIAL),), scenario_ids=("x",),
                                        evaluate_on=("kinematic",))
    units = plan_scenario_units(["commonroad-rule", "hddqn-pid"], ["mujoco", "kinematic"],
                                files_label([str(SET)]), 2, settings)
    assert [u.name for u in units] == [
        "commonroad-rule__commonroad__rule__seed0", "commonroad-rule__commonroad__rule__seed1",
        "hddqn-pid__commonroad__mujoco__seed0", "hddqn-pid__commonroad__mujoco__seed1",
        "hddqn-pid__commonroad__kinematic__seed0", "hddqn-pid__commonroad__kinematic__seed1"]
    assert files_label([str(TUTORIAL), str(US101)]) == "files"


def test_the_lane_change_matrix_gives_the_figures_main_gave(tmp_path, in_process):
    """slot-pid on the paper preset, 3 episodes per model: transfer.csv's rows as the code before
    the scenario-file matrix wrote them (the same command, byte for byte); the single-track row
    as the model integrates since its substep is sized for a control period's slowest speed
    (hrl_mujoco/sim/reduced.py: its jerk figures moved in the third decimal)."""
    out = tmp_path / "t"
    assert main(["transfer", "--methods", "slot-pid", "--dynamics", "kinematic",
                 "--evaluate-on", "kinematic,single_track", "--scenarios", "paper", "--seeds",
                 "1", "--episodes", "6", "--eval-episodes", "3", "--workers", "1", "--quiet",
                 "--out", str(out)]) == 0
    assert (out / "transfer.csv").read_text().splitlines()[1:] == [
        ("slot-pid,paper,-,kinematic,1,100,100,100,0,0,0,0,0,0,0.953067,0.953067,0.953067,"
        "0.798786,0.798786,0.798786"),
        ("slot-pid,paper,-,single_track,1,100,100,100,0,0,0,0,0,0,0.94729,0.94729,0.94729,"
        "0.798539,0.798539,0.798539")]


@pytest.mark.slow
def test_trained_units_on_two_files_train_on_their_model_and_repeat_exactly(tmp_path):
    """Through the process pool: an agent per training model across two files, scored on every
    model; the same command in another folder gives the same matrix and weights."""
    args = ["transfer", "--scenarios", f"{TUTORIAL},{US101}", "--methods", "hddqn-pid",
            "--dynamics", "kinematic,single_track", "--evaluate-on", "kinematic,single_track",
            "--seeds", "1", "--episodes", "4", "--eval-episodes", "2", "--workers", "1",
            "--quiet"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([*args, "--out", str(a)]) == 0
    rows = _csv(a)
    assert [(r["trained_on"], r["evaluated_on"]) for r in rows] == [
        ("kinematic", "kinematic"), ("kinematic", "single_track"),
        ("single_track", "kinematic"), ("single_track", "single_track")]
    for model in ("kinematic", "single_track"):
        cell = a / "cells" / f"hddqn-pid__files__{model}__seed0"
        config = json.loads((cell / "run" / "config.json").read_text())
        assert config["env_overrides"]["dynamics"] == model
        assert config["scenario_ids"] == ["ZAM_Tutorial-1_1_T-1", "USA_US101-3_3_T-1"]
        assert (cell / "policy.pt").exists()
    assert main([*args, "--out", str(b)]) == 0
    assert (b / "transfer.csv").read_bytes() == (a / "transfer.csv").read_bytes()
    for model in ("kinematic", "single_track"):
        name = f"cells/hddqn-pid__files__{model}__seed0/policy.pt"
        assert (b / name).read_bytes() == (a / name).read_bytes()
