"""The Table I grid: intervals with known answers, claims, both runners, resuming."""

import json
import math

import pytest

from hrl_mujoco.cli import main
from hrl_mujoco.eval import table_report
from hrl_mujoco.eval.statistics import mean_ci


def test_mean_ci_matches_student_t():
    mean, half = mean_ci([90.0, 95.0, 100.0])
    assert mean == 95.0
    assert half == pytest.approx(4.303 * 5.0 / math.sqrt(3), rel=1e-3)  # t(0.975, 2) = 4.303
    assert math.isnan(mean_ci([80.0])[1])
    assert math.isnan(mean_ci([])[0])


def row(method, noise, success, invasion=0.0, convergence=500.0):
    r = {"method": method, "noise": noise, "seeds": 3}
    for key, _, _ in table_report.COLUMNS:
        r[key] = (0.0, 0.0)
    r.update(success_rate=(success, 1.0), lane_invasion_rate=(invasion, 0.0),
             convergence_episode=(convergence, 50.0))
    return r


def test_claims_are_judged_with_their_intervals():
    rows = [row("ddqn-pid", False, 90.0, convergence=900.0), row("hddqn", False, 95.0, 12.0),
            row("hddqn-pid", False, 99.0), row("hddqn-pid", True, 96.5),
            row("slot-pid", True, 80.0), row("hddqn-pid-lstm", False, 99.0),
            row("hddqn-pid-lstm", True, 97.0)]
    verdicts = {claim: verdict for claim, verdict, _ in table_report.check_claims(rows)}
    assert verdicts["PID rows show no lane invasions while direct control does"] == "holds"
    assert verdicts["the hierarchy beats flat DDQN on success (no noise)"] == "holds"
    assert verdicts["the hierarchy converges in fewer episodes than flat DDQN"] == "holds"
    assert verdicts["under noise the LSTM variant beats slot-pid on success"] == "holds"
    # 97 +- 1 against 96.5 +- 1: the intervals overlap.
    assert verdicts["under noise the LSTM variant beats hddqn-pid on success"] == "not significant"


ARGS = ["--seeds", "1", "--episodes", "6", "--eval-episodes", "3",
        "--methods", "slot-pid,hddqn-pid", "--quiet", "--workers", "2"]


def table_rows(folder):
    return [line for line in (folder / "table.md").read_text().splitlines()
            if line.startswith(("| slot-pid", "| hddqn-pid"))]


def test_small_grid_on_both_runners_gives_the_same_table_and_resumes(tmp_path):
    local, ray_dir = tmp_path / "local", tmp_path / "ray"
    assert main(["table", *ARGS, "--out", str(local)]) == 0
    for name in ("table.md", "table.csv", "cells.json", "training_curves.png"):
        assert (local / name).exists()
    cells = json.loads((local / "cells.json").read_text())["cells"]
    assert len(cells) == 4 and {c["cell"]["method"] for c in cells} == {"slot-pid", "hddqn-pid"}
    pytest.importorskip("ray")
    assert main(["table", *ARGS, "--runner", "ray", "--out", str(ray_dir)]) == 0
    assert table_rows(local) == table_rows(ray_dir)
    # A rerun keeps the finished cells (their files are not rewritten).
    cell_file = next((local / "cells").glob("hddqn-pid__clean__seed0/cell.json"))
    stamp = cell_file.stat().st_mtime_ns
    assert main(["table", *ARGS, "--out", str(local)]) == 0
    assert cell_file.stat().st_mtime_ns == stamp


def test_a_grid_folder_with_other_settings_is_refused(tmp_path, capsys):
    out = tmp_path / "grid"
    out.mkdir()
    (out / "grid.json").write_text(json.dumps({"episodes": 1}))
    assert main(["table", "--out", str(out), "--methods", "slot-pid", "--quiet"]) == 2
    assert "other settings" in capsys.readouterr().err


def test_unknown_method_is_refused(tmp_path, capsys):
    assert main(["table", "--out", str(tmp_path / "x"), "--methods", "slot-pid,magic"]) == 2
    assert "unknown method 'magic'" in capsys.readouterr().err
