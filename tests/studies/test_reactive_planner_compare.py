"""benchmarks/reactive_planner_compare.py: the planner's records scored with the testbed's
score, the installed planner derived from a --fix record; and, where a venv with
commonroad-reactive-planner exists (CRP_PYTHON, else /work/venvs/crp/bin/python; skipped
otherwise: the planner pins commonroad-io 2024.3), the driver's record of one file."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
from pathlib import Path

import pytest

from hrl_mujoco.envs.commonroad.reader import read_scenario

ROOT = Path(__file__).resolve().parents[2]
HIGHWAY = ROOT / "mjcf_scenes" / "commonroad" / "USA_US101-3_3_T-1.xml"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


compare = _module("reactive_planner_compare")


def _record(steps: int = 20, lateral: float = 0.0, ending: str = "timeout") -> dict:
    """A --fix record driving straight on from the file's start at its start speed."""
    sc = read_scenario(HIGHWAY)
    st = sc.start
    c, s = math.cos(st.yaw), math.sin(st.yaw)
    states = [[st.time_step + k, st.x + c * st.speed * k * sc.dt - s * lateral,
               st.y + s * st.speed * k * sc.dt + c * lateral, st.yaw, st.speed]
              for k in range(steps)]
    return {"file": HIGHWAY.name, "fixes": ["projection_domain"], "states": states,
            "ending": ending, "dt": sc.dt, "initial_time_step": st.time_step,
            "vehicle": {"length": 4.508, "width": 1.61}, "fix_engaged": 0,
            "fix_first_step": None, "collision": None, "crash": None,
            "no_feasible_trajectory": None}


def test_installed_episode_is_the_fixed_one_cut_where_the_fix_first_engaged():
    record = {**_record(), "fix_engaged": 3, "fix_first_step": 7}
    installed = compare.installed(record)
    assert installed["ending"] == "crash" and installed["crash"]["time_step"] == 7
    assert [r[0] for r in installed["states"]] == list(range(8))
    untouched = _record()
    assert compare.installed(untouched) is untouched
    both = {**record, "standstill_fix_engaged": 1, "standstill_fix_first_step": 4}
    derived = compare.installed(both)
    assert derived["crash"]["time_step"] == 4 and "TypeError" in derived["crash"]["reason"]
    assert len(derived["states"]) == 5


def test_scores_follow_the_states():
    road = compare.Road(read_scenario(HIGHWAY))
    on = compare.score_planner(road, _record())
    assert on["drivable_area_ok"] and on["off_road_time_s"] is None and on["score"] > 0.0
    off = compare.score_planner(road, _record(lateral=60.0))
    assert not off["drivable_area_ok"] and off["score"] == 0.0
    crashed = compare.score_planner(road, {**_record(), "ending": "crash"})
    assert crashed["score"] == 0.0
    summary = compare.summary([on, off, crashed])
    assert summary["endings"]["timeout"] == 2 and summary["endings"]["crash"] == 1
    assert summary["left_road"] == 1


def _planner_python() -> str | None:
    python = os.environ.get("CRP_PYTHON", "/work/venvs/crp/bin/python")
    if not Path(python).is_file():
        return None
    probe = subprocess.run([python, "-c", "import commonroad_rp.reactive_planner"],
                           check=False, capture_output=True)
    return python if probe.returncode == 0 else None


@pytest.mark.slow
def test_the_driver_records_one_episode_the_compare_script_scores(tmp_path):
    python = _planner_python()
    if python is None:
        pytest.skip("no interpreter with commonroad-reactive-planner")
    subprocess.run([python, str(ROOT / "benchmarks" / "reactive_planner.py"), str(HIGHWAY),
                    "--out", str(tmp_path / "run"), "--fix"], check=True, capture_output=True)
    (record,) = [json.loads(line) for line in
                 (tmp_path / "run" / "records.jsonl").read_text().splitlines()]
    assert record["ending"] in compare.ENDINGS and record["states"]
    assert record["states"][0][0] == record["initial_time_step"]
    compare.main([str(tmp_path / "run" / "records.jsonl"), "--scenarios",
                  str(HIGHWAY.parent), "--out", str(tmp_path / "cmp")])
    rows = [json.loads(line) for line in (tmp_path / "cmp" / "scores.jsonl").read_text()
            .splitlines()]
    assert {r["method"] for r in rows} == {"installed", "fixed"}
