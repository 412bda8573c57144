"""benchmarks/bend_footprints.py on a committed junction file: through the tight right turn the
recorded cars' corners stay on the road (their boxes do not: the road's inner corner reaches
into them), and a rolling car's body on the same tracks puts its corners off it."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# The ego's route turns right into a lane 2.6 m wide on a radius of about 4 m.
FILE = ROOT / "results/commonroad/benchmark/set/real/CHN_Sha-1_1_T-1.xml.gz"


def test_recorded_boxes_stay_on_the_road_where_a_rolling_body_on_their_tracks_leaves_it(
        benchmark_script):
    bf = benchmark_script("bend_footprints")
    found = bf.file_bends(str(FILE))
    assert found["route_bend"]
    cars = found["cars"]
    on_route = [c for c in cars if c["on_route"]]
    assert len(cars) == 6 and len(on_route) == 2
    assert all(c["off"]["recorded"] is None for c in cars)
    # ... yet the road's inner corner reaches into every recorded box between its corners
    # (CommonRoad's checker tests the whole box).
    assert all(c["area_off"]["recorded"] is not None and c["area_off"]["recorded"] > 0.3
               for c in cars)
    assert all(c["off"]["ego rolling"] is not None and c["off"]["ego rolling"] > 0.2
               for c in cars)
    # The recorded orientation is the track's direction; the rolling body's is 10 deg or more
    # out of the bend.
    assert all(abs(c["orientation_out_deg"]) < 3.0 and c["rolling_out_deg"] > 10.0
               for c in cars)
    lines = bf.summary([found], {found["scenario_id"]: "collision"})
    route_line = ("- on the ego's route, recorded: a corner off the road in the bend 0 of 2; "
                  "the box not within the road 2")
    assert any(line.startswith(route_line) for line in lines)
    assert lines[-1].startswith("- the planner (MuJoCo, replay) without the goal: 1 of the 1 ")


def test_a_car_without_a_bend_is_left_out(benchmark_script):
    import math

    import numpy as np
    import shapely

    from hrl_mujoco.envs.commonroad.reader import RecordedObstacle

    bf = benchmark_script("bend_footprints")
    t = np.arange(0.0, 5.0, 0.1)
    straight = RecordedObstacle(1, "car", 4.5, 1.8, False, t, 10.0 * t, 0.0 * t, 0.0 * t,
                                10.0 + 0.0 * t)
    road = shapely.box(-10.0, -5.0, 100.0, 5.0)
    assert bf.car_in_bends(straight, road, (2.25, 0.9), 1.35) is None
    # A car that brakes to a stop heading north-east: standing, its positions' gradient is 0,
    # and its direction stays the one it moved in (no bend at the stop).
    along = np.where(t < 1.25, 10.0 * t - 4.0 * t * t, 6.25)  # braking at 8 m/s^2
    stopping = RecordedObstacle(2, "car", 4.5, 1.8, False, t, along * 0.6, along * 0.8,
                                np.full_like(t, math.atan2(0.8, 0.6)), np.gradient(along, t))
    assert bf.car_in_bends(stopping, shapely.box(-10.0, -10.0, 100.0, 100.0), (2.25, 0.9),
                           1.35) is None
