"""benchmarks/commonroad_crosscheck.py against evaluate's figures, where an interpreter with
commonroad-crime and commonroad-drivability-checker exists (CRIME_PYTHON, else
/tmp/crime/bin/python; skipped otherwise: crime pins commonroad-io~=2024.3)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from hrl_mujoco.cli import main

ROOT = Path(__file__).resolve().parents[2]
HIGHWAY = ROOT / "mjcf_scenes" / "commonroad" / "USA_US101-3_3_T-1.xml"


def _crime_python() -> str | None:
    python = os.environ.get("CRIME_PYTHON", "/tmp/crime/bin/python")
    if not Path(python).is_file():
        return None
    code = "import commonroad_crime, commonroad_dc.feasibility.feasibility_checker"
    probe = subprocess.run([python, "-c", code], check=False, capture_output=True)
    return python if probe.returncode == 0 else None


# Each method's episode of US101-3_3 (seed 0): evaluate's smallest TTC and THW [s].
KNOWN_EPISODES = {"pdm-planner": (3.293, 0.837), "commonroad-rule": (1.368, 0.675)}


@pytest.mark.slow
@pytest.mark.parametrize("method", sorted(KNOWN_EPISODES))
def test_crime_and_the_feasibility_checker_agree_with_evaluate(tmp_path, method):
    python = _crime_python()
    if python is None:
        pytest.skip("no interpreter with commonroad-crime and commonroad-drivability-checker")
    metrics, check = tmp_path / "metrics.json", tmp_path / "check.json"
    assert main(["evaluate", "--scenario", str(HIGHWAY), "--method", method, "--episodes", "1",
                 "--quiet", "--json", str(metrics), "--solutions", str(tmp_path / "sols")]) == 0
    subprocess.run([python, str(ROOT / "benchmarks" / "commonroad_crosscheck.py"),
                    str(metrics), "--out", str(check)], check=True, capture_output=True)
    (row,) = json.loads(check.read_text())["per_episode"]
    assert row["states"] == 31 and row["feasible"] == {"KS": True, "ST": True}
    ours = json.loads(metrics.read_text())["per_episode"][0]
    ttc, thw = KNOWN_EPISODES[method]
    assert ours["min_ttc_s"] == pytest.approx(ttc, abs=1e-3)
    assert ours["min_thw_s"] == pytest.approx(thw, abs=1e-3)
    # The testbed's definitions on crime's reference path and vehicles: within 0.02 s.
    assert row["crime_path_min_ttc_s"] == pytest.approx(ours["min_ttc_s"], abs=0.02)
    assert row["crime_path_min_thw_s"] == pytest.approx(ours["min_thw_s"], abs=0.02)
    # crime's own: constant-acceleration TTC finds no collision (the ego brakes); its THW
    # (the driven trajectory reaching the leader's rear) is longer.
    assert row["crime_min_ttc_s"] is None
    assert row["crime_min_thw_s"] == pytest.approx(0.90, abs=0.005)
