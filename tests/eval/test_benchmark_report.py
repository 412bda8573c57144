"""The benchmark's reports from records alone: families, the table by family x ending, the
set summary, and the fidelity list's cause on synthetic pairs of traces."""

from __future__ import annotations

import math

import pytest

from hrl_mujoco.eval.benchmark_report import (
    cause_text,
    distance_to_path,
    family,
    fidelity_list,
    fidelity_markdown,
    set_summary,
    skipped_files,
    table_markdown,
    where_paths_part,
)

ENDINGS = ("goal", "collision", "off_road", "timeout")


def test_family_is_the_country_location_part_of_the_name():
    assert family("USA_US101-6_1_T-1.xml") == "USA_US101"
    assert family("/sets/real/DEU_Muc-3_1_T-1.xml") == "DEU_Muc"
    assert family("C-USA_Lanker-2_1_T-1.xml") == "USA_Lanker"
    assert family("CHN_Sha-12_1_T-1.xml.gz") == "CHN_Sha"
    assert family("bad.xml") == "bad"


def _trace(n: int, lateral_from: int | None = None, vy: float = 1.0, dt: float = 0.1):
    """A car at 10 m/s along x; from step ``lateral_from`` on it moves sideways at ``vy``."""
    xs, ys, lat = [], [], []
    y = 0.0
    for k in range(n):
        moving = lateral_from is not None and k > lateral_from
        if moving:
            y += vy * dt
        xs.append(10.0 * dt * k)
        ys.append(y)
        lat.append(vy if moving else 0.0)
    return {"time_step": list(range(3, 3 + n)), "x": xs, "y": ys, "yaw": [0.0] * n,
            "speed": [10.0] * n, "lateral_speed": lat, "yaw_rate": [0.0] * n,
            "steer": [0.0] * n}


def _record(file, model, termination, trace=None, **extra):
    return {"file": file, "family": family(file), "scenario_id": file.removesuffix(".xml"),
            "dynamics": model, "traffic": "replay", "termination": termination,
            "time_s": 1.0, "dt": 0.1, "trace": trace or _trace(20), **extra}


def test_paths_part_where_the_deviation_first_passes_the_threshold():
    a, b = _trace(20), _trace(20, lateral_from=4, vy=1.0)
    part = where_paths_part(a, b, dt=0.1, deviation_m=0.5)
    # b's y after step k > 4 is 0.1 (k - 4): 0.6 m at k = 10, the first past 0.5 m.
    assert part["parted"] and part["time_step"] == 3 + 10
    assert part["time_s"] == pytest.approx(1.0)
    assert part["deviation_m"] == pytest.approx(0.6) and part["gap_m"] == pytest.approx(0.6)
    assert part["along_m"] == pytest.approx(0.0) and part["across_m"] == pytest.approx(0.6)
    assert part["sideslip_rad"] == pytest.approx([0.0, math.atan2(1.0, 10.0)])
    assert part["lateral_speed_gap_mps"] == pytest.approx(1.0)
    assert part["common_steps"] == 20


def test_paths_that_stay_close_report_their_largest_deviation():
    a, b = _trace(20), _trace(20, lateral_from=15, vy=0.5)
    part = where_paths_part(a, b, dt=0.1)
    assert not part["parted"]
    assert part["deviation_m"] == pytest.approx(0.2)
    # The states at the last common step: b still moving sideways.
    assert part["time_step"] == 3 + 19 and part["lateral_speed_gap_mps"] == pytest.approx(0.5)
    assert "largest 0.20 m" in cause_text(part, ("mujoco", "kinematic"))


def test_a_model_running_behind_on_the_same_path_does_not_part():
    a = _trace(20)
    b = {**a, "x": [0.8 * x for x in a["x"]], "speed": [8.0] * 20}  # 2 m/s slower
    part = where_paths_part(a, b, dt=0.1)
    assert not part["parted"] and part["deviation_m"] == pytest.approx(0.0)
    assert part["gap_m"] == pytest.approx(0.2 * 19.0)  # 19 m against 15.2 m at the last step
    assert distance_to_path(5.0, 3.0, [0.0, 10.0], [0.0, 0.0]) == pytest.approx(3.0)
    assert distance_to_path(13.0, 4.0, [0.0, 10.0], [0.0, 0.0]) == pytest.approx(5.0)


def test_the_fidelity_list_names_files_whose_endings_differ_with_the_cause():
    records = [
        _record("A-1_1_T-1.xml", "mujoco", "off_road", _trace(20, lateral_from=4),
                end_state={"speed": 10.0, "lateral_speed": -2.0}),
        _record("A-1_1_T-1.xml", "kinematic", "goal",
                end_state={"speed": 10.0, "lateral_speed": 0.0}),
        _record("B-1_1_T-1.xml", "mujoco", "goal"),
        _record("B-1_1_T-1.xml", "kinematic", "goal"),
        _record("C-1_1_T-1.xml", "mujoco", "goal", score=90.0),
        _record("C-1_1_T-1.xml", "kinematic", "goal", score=70.0),
        _record("D-1_1_T-1.xml", "mujoco", "goal", score=90.0),
        _record("D-1_1_T-1.xml", "kinematic", "goal", score=85.0),
    ]
    entries = fidelity_list(records, ("mujoco", "kinematic"))
    assert [e["scenario_id"] for e in entries] == ["A-1_1_T-1", "C-1_1_T-1"]
    first = entries[0]
    assert first["models"] == ["mujoco", "kinematic"]
    assert first["endings"] == ["off_road", "goal"]
    assert first["part"]["parted"] and first["part"]["time_step"] == 13
    assert first["cause"].startswith("paths part at 1.0 s (step 13: kinematic 0.60 m from "
                                     "mujoco's path")
    assert "sideslip mujoco 0.100 rad, kinematic 0.000 rad" in first["cause"]
    assert first["end_sideslip_rad"] == pytest.approx([math.atan2(-2.0, 10.0), 0.0])
    assert "at their ends: sideslip mujoco -0.197 rad, kinematic 0.000 rad" in first["cause"]
    assert entries[1]["scores"] == [90.0, 70.0]
    text = fidelity_markdown(entries)
    assert "| A-1_1_T-1 | replay | mujoco / kinematic | off_road / goal |" in text


def test_the_summary_counts_endings_by_family_with_score_and_fault_where_given():
    records = [
        _record("USA_US101-1_1_T-1.xml", "mujoco", "collision", at_fault=False, score=0.0),
        _record("USA_US101-2_1_T-1.xml", "mujoco", "collision", at_fault=True, score=0.0),
        _record("DEU_Muc-1_1_T-1.xml", "mujoco", "goal", at_fault=False, score=90.0),
        {**_record("bad.xml", "mujoco", None), "skipped": "scenario file bad.xml: malformed"},
        {**_record("DEU_Muc-2_1_T-1.xml", "mujoco", None), "error": "RuntimeError: x"},
        _record("DEU_Muc-1_1_T-1.xml", "kinematic", "goal"),
    ]
    summary = set_summary(records, ENDINGS)
    assert list(summary) == ["mujoco/replay", "kinematic/replay"]
    mujoco = summary["mujoco/replay"]
    assert mujoco["files"] == 4
    assert mujoco["endings"] == {"goal": 1, "collision": 2, "off_road": 0, "timeout": 0,
                                 "error": 1}
    assert mujoco["mean_score"] == pytest.approx(30.0) and mujoco["at_fault_collisions"] == 1
    assert mujoco["by_family"]["USA_US101"]["endings"]["collision"] == 2
    assert "bad" not in mujoco["by_family"]
    kinematic = summary["kinematic/replay"]
    assert kinematic["mean_score"] is None and kinematic["at_fault_collisions"] is None
    skipped = skipped_files(records)
    assert skipped == [{"file": "bad.xml", "reason": "scenario file bad.xml: malformed"}]
    text = table_markdown(summary, skipped)
    assert "| family | files | goal | collision | off_road | timeout | error | mean score | " \
           "at-fault collisions |" in text
    assert "| **all** | 4 | 1 | 2 | 0 | 0 | 1 | 30.0 | 1 |" in text
    assert "| **all** | 1 | 1 | 0 | 0 | 0 |" in text  # kinematic: no error column
    assert "- bad.xml: scenario file bad.xml: malformed" in text
