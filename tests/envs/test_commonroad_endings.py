"""The endings of CommonRoad episodes on real lanelet networks: the drivable area (a closed
union of the lanelets), the sideslip judged on a moving car only, goals without a time interval,
the goal's time window in the observation, gzip-compressed files, polygon obstacles."""

from __future__ import annotations

import dataclasses
import gzip
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely

from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.commonroad.reader import (
    DEFAULT_HORIZON,
    ROAD_CLOSING,
    drivable_area,
    horizon,
    read_scenario,
)
from hrl_mujoco.envs.task import SIDESLIP_MIN_SPEED, sideslip
from hrl_mujoco.studies.commonroad_study import run_episode

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"
JUNCTION = SET / "FRA_Anglet-1_1_T-1.xml"  # an urban network with an intersection


def _env(path, **overrides) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, **overrides)


def _edited(tmp_path: Path, old: str, new: str, name: str = "edited.xml") -> Path:
    text = SIMPLE.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def test_the_closing_fills_a_gap_between_lanelets_but_not_the_outside():
    left = shapely.box(0.0, 0.0, 10.0, 3.5)
    right = shapely.box(0.0, 3.5 + 0.4, 10.0, 7.4)  # a 0.4 m gap between the two lanelets
    road = drivable_area([left, right])
    assert shapely.contains_xy(road, 5.0, 3.7)  # in the gap
    assert not shapely.contains_xy(road, 5.0, 7.4 + ROAD_CLOSING)  # beside the road
    assert not shapely.contains_xy(road, 10.0 + ROAD_CLOSING, 2.0)  # past its end
    # A gap wider than twice the closing stays a hole.
    apart = drivable_area([left, shapely.box(0.0, 3.5 + 2.5 * ROAD_CLOSING, 10.0, 9.0)])
    assert not shapely.contains_xy(apart, 5.0, 3.5 + 1.25 * ROAD_CLOSING)


def test_the_ego_footprint_along_every_centre_line_of_a_junction_network_is_on_the_road():
    env = _env(JUNCTION)
    env.reset(seed=0)
    sc, (hx, _) = env.scenario, env.physics.ego_half_extents
    poses = 0
    for k, ll in sc.network.lanelets.items():
        lane = sc.network.lane_polyline(k)
        s0, _ = lane.project(*ll.center[0])
        s1, _ = lane.project(*ll.center[-1])
        # The lanelet's stretch of its lane, half a car clear of the lane's ends.
        for s in np.arange(max(s0, hx + 0.2), min(s1, lane.length - hx - 0.2), 0.5):
            x, y = lane.point(float(s))
            ego = dataclasses.replace(env.physics.ego(), x=x, y=y, yaw=lane.heading(float(s)))
            corners = env._corners(ego)
            assert shapely.contains_xy(sc.road, corners[:, 0], corners[:, 1]).all(), (k, s)
            poses += 1
    assert poses > 1000


def test_the_kinematic_model_following_its_lane_through_a_junction_stays_on_the_road():
    env = _env(JUNCTION, dynamics="kinematic")
    for seed in range(2):
        env.reset(seed=seed)
        while True:
            _, _, terminated, truncated, info = env.step((0, 1))
            if terminated or truncated:
                break
        assert info["termination"] != "off_road"
        assert env.episode_record()["drivable_area_ok"]


def test_a_car_at_rest_never_ends_loss_of_control(tmp_path):
    path = _edited(tmp_path, "<exact>22.0</exact>\n      </velocity>\n      <yawRate>",
                   "<exact>0.0</exact>\n      </velocity>\n      <yawRate>")
    bound = 0.01
    env = _env(path, loss_of_control_sideslip=bound)
    env.reset(seed=0)
    largest_at_rest = 0.0
    while True:
        _, _, terminated, truncated, info = env.step((0, 2))  # slower: it stays at rest
        ego = env.physics.ego()
        if math.hypot(ego.speed, ego.lateral_speed) <= SIDESLIP_MIN_SPEED:
            largest_at_rest = max(largest_at_rest, abs(sideslip(ego, env.vehicle.b)))
        if terminated or truncated:
            break
    # The sideslip angle of a car at rest is noise past any bound; it is not judged.
    assert largest_at_rest > bound
    assert info["termination"] != "loss_of_control"


def _without_goal_states(tmp_path: Path) -> Path:
    """The tutorial file with a planning problem of no goal state (commonroad-io's 2020a reader
    needs a goal state's time; a goal of no states has no time interval, as some files have)."""
    text = SIMPLE.read_text()
    start, end = text.index("    <goalState>"), text.index("</goalState>") + len("</goalState>\n")
    path = tmp_path / "no_goal.xml"
    path.write_text(text[:start] + text[end:])
    return path


def test_a_goal_without_a_time_interval_is_driven_to_the_obstacles_horizon(tmp_path):
    sc = read_scenario(_without_goal_states(tmp_path))
    last_recorded = max(sc.start.time_step + round(float(o.times[-1]) / sc.dt)
                        for o in sc.obstacles if not o.static)
    assert not sc.goal.state_list and sc.goal_window is None
    assert sc.last_time_step == last_recorded
    env = _env(sc.path)
    obs, _ = env.reset(seed=0)
    assert obs[39] == 0.0 and obs[40] == pytest.approx(sc.time_limit, abs=1e-6)
    record = run_episode(env, 0)
    # A goal of no states is never reached (GoalRegion.is_reached): the episode ends with the
    # step that reaches the horizon (a step lasts at most 1 s past its waypoint's time).
    assert record["termination"] == "timeout"
    assert sc.time_limit - 1e-9 <= record["time_s"] < sc.time_limit + 1.0
    assert record["route_length_m"] is None


def test_the_horizon_without_a_goal_time_nor_moving_obstacles_is_the_default():
    assert horizon(None, [], 10, 0.1) == 10 + round(DEFAULT_HORIZON / 0.1)
    assert horizon((12, 30), [], 10, 0.1) == 30
    assert horizon(None, [], 10, 0.1, goal_end=50) == 50  # a goal state without a time interval


def test_the_observation_carries_the_goals_time_window():
    env = _env(SIMPLE)  # goal time steps 35-40 from the start at 0, 0.1 s steps
    obs, _ = env.reset(seed=0)
    assert obs.shape == (41,)
    assert obs[39] == pytest.approx(3.5) and obs[40] == pytest.approx(4.0)
    obs, *_ = env.step((0, 1))
    t = env.physics.time
    assert t > 0.0
    assert obs[39] == pytest.approx(3.5 - t, abs=1e-5)
    assert obs[40] == pytest.approx(4.0 - t, abs=1e-5)


def test_a_gzip_compressed_file_gives_the_same_episode(tmp_path):
    packed = tmp_path / "tutorial.xml.gz"
    packed.write_bytes(gzip.compress(SIMPLE.read_bytes()))
    plain, zipped = run_episode(_env(SIMPLE), 3), run_episode(_env(packed), 3)
    assert plain == zipped


def test_a_polygon_obstacle_is_its_enclosing_box(tmp_path):
    obstacle = """<staticObstacle id="999">
    <type>parkedVehicle</type>
    <shape>
      <polygon>
        <point><x>100.0</x><y>-22.0</y></point>
        <point><x>104.0</x><y>-22.0</y></point>
        <point><x>104.0</x><y>-20.0</y></point>
        <point><x>100.0</x><y>-20.0</y></point>
      </polygon>
    </shape>
    <initialState>
      <position><point><x>0.0</x><y>0.0</y></point></position>
      <orientation><exact>0.0</exact></orientation>
      <time><exact>0</exact></time>
    </initialState>
  </staticObstacle>
  <planningProblem"""
    path = _edited(tmp_path, "<planningProblem", obstacle)
    sc = read_scenario(path)
    box = next(o for o in sc.obstacles if o.id == 999)
    assert box.static and (box.length, box.width) == pytest.approx((4.0, 2.0))
    assert (box.x[0], box.y[0]) == pytest.approx((102.0, -21.0))
    assert math.sin(box.yaw[0]) == pytest.approx(0.0, abs=1e-9)
    env = _env(path)  # the scene builds with the box
    env.reset(seed=0)


def test_the_planning_problems_own_vehicle_among_the_obstacles_is_not_replayed(tmp_path):
    # The tutorial's recorded car moved to the ego's start (15, 0), heading 0, at time step 0:
    # a file that keeps the ego's own recording among its obstacles.
    path = _edited(tmp_path, "<x>2.25</x>\n          <y>3.5</y>", "<x>15.0</x>\n          <y>0.0</y>")
    sc = read_scenario(path)
    assert 42 not in [o.id for o in sc.obstacles]
    assert any("obstacle(s) 42: the planning problem's own vehicle" in i for i in sc.ignored)
    assert 42 in [o.id for o in read_scenario(SIMPLE).obstacles]  # elsewhere it stays
    record = run_episode(_env(path), 0)
    assert record["termination"] == "goal"


def test_a_start_over_the_road_edge_is_not_leaving_the_road(tmp_path):
    # The start 1.0 m right of the lane centre: the right corners (0.9 m further) lie 0.1 m
    # past the road's edge at y = -1.8 (the lanelet's -1.75 and the 5 cm tolerance).
    path = _edited(tmp_path, "<x>15</x>\n          <y>0</y>", "<x>15</x>\n          <y>-1.0</y>")
    env = _env(path)
    env.reset(seed=0)
    corners = env._corners(env.physics.ego())
    assert not shapely.contains_xy(env.scenario.road, corners[:, 0], corners[:, 1]).all()
    assert not env.on_road
    record = run_episode(env, 0)
    assert record["termination"] == "goal"
    assert env.on_road  # the lane following brought the footprint onto the road


def test_a_car_on_the_road_ends_off_road_when_a_corner_crosses_its_edge(tmp_path):
    # Heading 0.3 rad to the right at 22 m/s from the lane centre: the footprint starts on the
    # road and its front right corner crosses the edge before the lane following turns it.
    old = """      <orientation>
        <exact>0.0</exact>
      </orientation>
      <time>
        <exact>0</exact>
      </time>
      <velocity>
        <exact>22.0</exact>"""
    path = _edited(tmp_path, old, old.replace("<exact>0.0</exact>", "<exact>-0.3</exact>", 1))
    env = _env(path)
    env.reset(seed=0)
    assert env.on_road
    record = run_episode(env, 0)
    assert record["termination"] == "off_road" and not record["drivable_area_ok"]
    ego = env.physics.ego()
    assert shapely.contains_xy(env.scenario.road, ego.x, ego.y)  # a corner, not the centre
