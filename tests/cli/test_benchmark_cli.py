"""``hrl-mujoco benchmark``: bad input is one line, exit 2, nothing written; a run prints its
table and keeps the wall time in summary.json's provenance."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from hrl_mujoco.cli import main

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"


def _refused(capsys, argv: list[str], expect: str) -> None:
    code = main(["benchmark", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and expect in err[0], err


@pytest.mark.parametrize("case", ["empty_folder", "traffic", "dynamics", "out_file", "strict",
                                  "twice", "preset", "checkpoint"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, case):
    out = tmp_path / "out"
    scenario, extra = str(SIMPLE), []
    if case == "empty_folder":
        (tmp_path / "empty").mkdir()
        scenario, expect = str(tmp_path / "empty"), "no .xml or .xml.gz files"
    elif case == "traffic":
        extra, expect = ["--traffic", "replay,swarm"], "--traffic: unknown value 'swarm'"
    elif case == "dynamics":
        extra, expect = ["--dynamics", "kinematic,rigid"], "--dynamics: unknown value 'rigid'"
    elif case == "out_file":
        out.write_text("x")
        expect = "is a file, not a folder"
    elif case == "strict":
        folder = tmp_path / "set"
        folder.mkdir()
        shutil.copy(SIMPLE, folder / SIMPLE.name)
        (folder / "not_commonroad.xml").write_text("<html></html>")
        scenario, extra, expect = str(folder), ["--strict"], "not_commonroad.xml"
    elif case == "twice":
        extra, expect = ["--dynamics", "kinematic,kinematic"], "given twice"
    elif case == "checkpoint":
        extra, expect = ["--checkpoint", str(tmp_path / "no_run")], "checkpoint not found"
    else:
        scenario, expect = "paper", "not a CommonRoad .xml file"
    _refused(capsys, ["--scenario", scenario, "--out", str(out), "--dynamics", "kinematic",
                      *extra], expect)
    assert out.is_file() if case == "out_file" else not out.exists()


def test_a_run_prints_its_table_and_records_its_wall_time(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["benchmark", "--scenario", str(SIMPLE), "--dynamics", "kinematic",
                 "--workers", "1", "--quiet", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "| ZAM_Tutorial | 1 |" in captured.out
    assert "1 files x 1 models x 1 traffic modes = 1 records" in captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["provenance"]["wall_seconds"] > 0
    assert summary["provenance"]["command"].startswith("hrl-mujoco benchmark")
    assert summary["by_model"]["kinematic/replay"]["files"] == 1
