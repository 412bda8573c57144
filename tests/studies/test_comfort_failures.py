"""benchmarks/comfort_failures.py on a committed file: the heading loop's schedule takes away
the start transient that broke nuPlan's comfort bounds."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# 28 m/s on a motorway, 1.6 degrees off its lane's heading at the start.
FILE = ROOT / "results/commonroad/benchmark/set/real/DEU_A99-1_1_T-1.xml.gz"


def test_the_unscheduled_heading_loop_breaks_the_bounds_at_the_start_and_the_schedule_does_not(
        benchmark_script):
    cf = benchmark_script("comfort_failures")
    unscheduled = cf.drive((str(FILE), "mujoco", "replay", 0.0))
    scheduled = cf.drive((str(FILE), "mujoco", "replay", None))  # the planner's own, 4.5 m/s
    assert unscheduled["termination"] == scheduled["termination"] == "goal"
    lateral = unscheduled["broken"]["lat_acceleration"]
    assert lateral["first_s"] == 0.0 and lateral["peak"] > 4.89 * 2
    assert scheduled["broken"] == {}
    lines = cf.summary([unscheduled, scheduled])
    assert "- comfortable: 1; uncomfortable: 1" in lines
    assert "- uncomfortable with a violation within the first 0.5 s: 1, only there: 1" in lines
