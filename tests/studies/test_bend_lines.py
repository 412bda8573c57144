"""benchmarks/bend_lines.py and the lattice of hrl_mujoco/agent/bend_lattice.py on two committed
junction files: one turn a rigid car's own line gets through where the planner's constant
offsets do not, and one that no line gets through even at the car's steering limit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parents[2]
SET = ROOT / "results/commonroad/benchmark/set/real"
# A right turn of radius 3.1 m on the centre line into a 2.5 m lane.
PASSABLE = SET / "CHN_Sha-7_1_T-1.xml.gz"
# A right turn of radius 3.6 m whose outer corner has a gap between the lanelets.
IMPASSABLE = SET / "CHN_Sha-12_1_T-1.xml.gz"


def test_a_rigid_cars_line_gets_through_where_the_planners_offsets_leave_the_road(
        benchmark_script):
    bl = benchmark_script("bend_lines")
    found = bl.file_bends(str(PASSABLE))
    [bend] = found["bends"]
    assert bend["curvature"] > 0.3
    assert bend["offsets"] == []  # centre line, +0.5 and -0.5 m: a corner off the road
    assert bend["margin"] == 0.15 and bend["at_limit"]
    # The line turns tighter than a car steers on no part of it (0.9 of the limit's 0.253).
    assert 0.2 < bend["line_curvature"] <= 0.9 * math.tan(0.6) / 2.7 + 1e-9
    # The files' driver takes the turn faster than the bend law allows on the line.
    [(speed, _lateral)] = bend["recorded"]
    assert speed > bend["line_speed"]


def test_no_line_gets_through_a_turn_with_a_gap_even_at_the_cars_limit(benchmark_script):
    bl = benchmark_script("bend_lines")
    [bend] = bl.file_bends(str(IMPASSABLE))["bends"]
    assert bend["margin"] is None and not bend["at_limit"]
    # Its six recorded cars take it at about 6 m/s, five of them above nuPlan's comfort bound.
    assert len(bend["recorded"]) == 6
    assert all(speed > 5.0 for speed, _ in bend["recorded"])
    assert sum(lateral > bl.COMFORT_LATERAL for _, lateral in bend["recorded"]) == 5
    lines = bl.summary([bl.file_bends(str(PASSABLE)), bl.file_bends(str(IMPASSABLE))],
                       {"CHN_Sha-7_1_T-1": "goal", "CHN_Sha-12_1_T-1": "collision"})
    assert lines[-1].startswith("- the planner (MuJoCo, replay) without the goal: 1 of these 2")


def test_a_lattice_line_keeps_every_corner_inside_the_road_by_its_margin():
    """The line checked from outside the search: its footprint at every point, from its own
    poses, against the road shrunk by the margin less a millimetre."""
    import warnings

    from hrl_mujoco.agent.bend_lattice import (
        BEND_LEAD,
        BEND_TAIL,
        Vehicle,
        search_line,
        tight_bends,
    )
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.config import ScenarioConfig

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=str(PASSABLE),
                            config=ScenarioConfig.from_overrides(dynamics="kinematic"))
    env.reset(seed=0)
    lane, road = env.lane, env.scenario.road
    hx, hy = env.physics.ego_half_extents
    car = Vehicle.of(env.vehicle, (hx, hy))
    [(lo, hi)] = tight_bends(lane, road, car, 0.0, lane.length)
    s_a = lo - BEND_LEAD
    line = search_line(lane, road, car, (*lane.point(s_a), lane.heading(s_a), 0.0),
                       hi + BEND_TAIL, 0.15)
    assert line is not None and lane.project(*line[-1, :2])[0] >= hi + BEND_TAIL
    inner = road.buffer(-0.149)
    c, s = np.cos(line[1:, 2]), np.sin(line[1:, 2])
    for fx, fy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        x = line[1:, 0] + fx * c - fy * s
        y = line[1:, 1] + fx * s + fy * c
        assert shapely.contains_xy(inner, x, y).all()
    # Consecutive points 0.1 m apart, the heading turning at the rear axle's curvature.
    step = np.hypot(*np.diff(line[:, :2], axis=0).T)
    assert np.all(np.abs(step - 0.1) < 0.02)
    env.close()
