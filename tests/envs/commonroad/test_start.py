"""The seeded start of a CommonRoad episode (hrl_mujoco/envs/commonroad/start.py): off by
default, one seed one episode, the draws' bounds, the time offset, the file's tolerances, and
the reactive drivers."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.commonroad.start import (
    START_DRAWS,
    StartRanges,
    Tolerances,
    draw_pose,
    file_tolerances,
    time_offset_limit,
)
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.sim.recorded_traffic import ReactiveTraffic

SET = Path(__file__).resolve().parents[3] / "mjcf_scenes" / "commonroad"
HIGHWAY = SET / "USA_US101-3_3_T-1.xml"  # goal window (30, 31): a time offset of at most 1
QUEUE = SET / "USA_US101-4_1_T-1.xml"  # goal window (90, 100)
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"
EVERY_DRAW = {"start_along_max": 2.0, "start_offset_max": 0.5, "start_speed_spread": 1.0,
              "start_heading_max": 0.05, "start_time_offset_max": 10}


def _env(path, **fields) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, **fields)


def _episode(env: CommonRoadEnv, seed: int) -> tuple[np.ndarray, str, int]:
    """The rule's episode from ``seed``: its trajectory, its ending and its first time step."""
    env.reset(seed=seed)
    first = env.time_step()
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(commonroad_rule(env))
        done = terminated or truncated
    return np.array(env.trajectory), info["termination"], first


def _along_across(env: CommonRoadEnv) -> tuple[float, float]:
    st, ego = env.scenarios[env.index].start, env.physics.ego()
    dx, dy = ego.x - st.x, ego.y - st.y
    return (dx * math.cos(st.yaw) + dy * math.sin(st.yaw),
            -dx * math.sin(st.yaw) + dy * math.cos(st.yaw))


def test_the_defaults_give_the_files_start_whatever_the_seed_and_draw_nothing():
    env = _env(QUEUE)
    st = env.scenarios[0].start
    trajectories = []
    for seed in (0, 7):
        env.reset(seed=seed)
        state = env.np_random.bit_generator.state
        ego = env.physics.ego()
        assert (ego.x, ego.y, ego.speed) == pytest.approx((st.x, st.y, st.speed), abs=1e-9)
        assert env.scenario is env.scenarios[0] and env.time_step() == st.time_step
        env.reset(seed=seed)
        assert env.np_random.bit_generator.state == state  # a reset of one file draws nothing
        trajectories.append(_episode(env, seed)[0])
    assert np.array_equal(trajectories[0], trajectories[1])


def test_one_seed_gives_one_episode_and_two_seeds_two_starts():
    env = _env(QUEUE, **EVERY_DRAW)
    first, again, other = _episode(env, 3), _episode(env, 3), _episode(env, 4)
    assert np.array_equal(first[0], again[0]) and first[1:] == again[1:]
    assert not np.array_equal(first[0][0], other[0][0])  # another start


def test_each_draw_stays_in_its_range():
    env = _env(QUEUE, **EVERY_DRAW)
    st = env.scenarios[0].start
    limit = time_offset_limit(env.scenarios[0], 10)
    assert limit == 10  # the window (90, 100) allows the full range
    offsets, alongs = set(), []
    for seed in range(12):
        env.reset(seed=seed)
        along, across = _along_across(env)
        ego = env.physics.ego()
        assert abs(along) <= 2.0 + 1e-9 and abs(across) <= 0.5 + 1e-9
        assert abs(ego.speed - st.speed) <= 1.0 + 1e-6
        assert abs(math.remainder(ego.yaw - st.yaw, 2 * math.pi)) <= 0.05 + 1e-9
        offset = env.time_step() - st.time_step
        assert 0 <= offset <= limit
        offsets.add(offset)
        alongs.append(along)
    assert len(offsets) > 3 and np.ptp(alongs) > 1.0


def test_the_across_and_speed_draws_are_those_they_always_were():
    """With only start_offset_max and start_speed_spread on, a try draws the offset across
    the heading and then the speed, as before the other draws existed."""
    sc = _env(HIGHWAY).scenarios[0]
    st = sc.start
    ranges = StartRanges(across=0.5, speed=2.0)
    mine = draw_pose(np.random.default_rng(5), st, ranges, Tolerances())
    rng = np.random.default_rng(5)
    d = float(rng.uniform(-0.5, 0.5))
    speed = max(st.speed + float(rng.uniform(-2.0, 2.0)), 0.0)
    assert (mine.x, mine.y, mine.yaw, mine.speed) == (
        st.x + d * -math.sin(st.yaw), st.y + d * math.cos(st.yaw), st.yaw, speed)


def test_the_time_offset_starts_later_in_the_recording_and_within_the_goal_window():
    env = _env(QUEUE, start_time_offset_max=10)
    base = env.scenarios[0]
    stride = round(base.dt / env.config.vehicle.physics_dt)
    recording = env._traffic_for(0).reset()
    for seed in range(8):
        env.reset(seed=seed)
        offset = env.time_step() - base.start.time_step
        if offset > 0:
            break
    assert offset > 0
    assert env.scenario.time_limit == pytest.approx(base.time_limit - offset * base.dt)
    replay = env.physics.replay
    present = recording.present[offset * stride]
    assert np.array_equal(replay.present[0], present)
    assert np.allclose(replay.x[0][present], recording.x[offset * stride][present], atol=1e-9)
    # A goal window one step wide allows a delay of one step; a window of none, none.
    assert time_offset_limit(_env(HIGHWAY).scenarios[0], 10) == 1
    env.config = env.config.replace(start_time_offset_max=0)
    env.reset(seed=seed)
    assert env.scenario is base and env.physics.replay is recording  # back on the file's start


def test_a_files_tolerances_bound_the_draws(tmp_path):
    """A planning problem whose initial state gives intervals and a position shape (made
    here from the tutorial file): the draws stay inside them."""
    text = SIMPLE.read_text()
    cut = text.index("<planningProblem")
    problem = (text[cut:]
               .replace("<velocity>\n        <exact>22.0</exact>",
                        "<velocity>\n        <intervalStart>21.5</intervalStart>"
                        "<intervalEnd>22.5</intervalEnd>", 1)
               .replace("<orientation>\n        <exact>0.0</exact>",
                        "<orientation>\n        <intervalStart>-0.02</intervalStart>"
                        "<intervalEnd>0.02</intervalEnd>", 1)
               .replace("<point>\n          <x>15</x>\n          <y>0</y>\n        </point>",
                        "<rectangle><length>2.0</length><width>0.4</width>"
                        "<orientation>0.0</orientation><center><x>15</x><y>0</y></center>"
                        "</rectangle>", 1))
    path = tmp_path / SIMPLE.name
    path.write_text(text[:cut] + problem)
    env = _env(path, start_along_max=3.0, start_offset_max=1.0, start_speed_spread=3.0,
               start_heading_max=0.2)
    tol = file_tolerances(path, env.scenarios[0].planning_problem_id)
    assert tol.speed == (21.5, 22.5) and tol.heading == (-0.02, 0.02)
    assert tol.position is not None and tol.position.area == pytest.approx(0.8)
    speeds = []
    for seed in range(10):
        env.reset(seed=seed)
        ego = env.physics.ego()
        assert 21.5 - 1e-6 <= ego.speed <= 22.5 + 1e-6
        assert -0.02 - 1e-9 <= ego.yaw <= 0.02 + 1e-9
        assert 14.0 - 1e-9 <= ego.x <= 16.0 + 1e-9 and abs(ego.y) <= 0.2 + 1e-9
        speeds.append(ego.speed)
    assert np.ptp(speeds) > 0.3  # drawn, not pinned to the centre
    assert file_tolerances(SIMPLE, env.scenarios[0].planning_problem_id) == Tolerances()


def test_the_reactive_drivers_are_drawn_per_episode_within_their_spread():
    env = _env(QUEUE, traffic="reactive", reactive_idm_spread=0.3)
    env.reset(seed=2)
    traffic = env.traffic
    assert isinstance(traffic, ReactiveTraffic) and traffic.path_count > 0
    drivers = traffic._drivers
    base = traffic.idm
    for name in ("min_gap", "headway_time", "accel_max", "decel_max"):
        factor = getattr(drivers, name) / getattr(base, name)
        assert factor.min() >= 0.7 - 1e-12 and factor.max() <= 1.3 + 1e-12
        assert np.ptp(factor) > 0.0  # each vehicle its own
    gaps = drivers.min_gap.copy()
    env.reset(seed=2)
    assert np.array_equal(traffic._drivers.min_gap, gaps)
    env.reset(seed=3)
    assert not np.array_equal(traffic._drivers.min_gap, gaps)
    plain = _env(QUEUE, traffic="reactive")
    plain.reset(seed=2)
    assert plain.traffic._drivers is None  # spread 0: every driver nuPlan's IDM


def test_the_idm_spread_needs_reactive_traffic():
    with pytest.raises(ValueError, match="reactive_idm_spread.*traffic = 'reactive'"):
        ScenarioConfig.from_overrides(reactive_idm_spread=0.2)
    with pytest.raises(ValueError, match="start_time_offset_max"):
        ScenarioConfig.from_overrides(start_time_offset_max=2.5)


def test_no_fitting_draw_falls_back_to_the_files_start(monkeypatch):
    """A start that fits nowhere (every draw refused): the file's own start, at its time."""
    from hrl_mujoco.envs.commonroad import start

    tries = []
    monkeypatch.setattr(start, "_fits", lambda *a: tries.append(1) and False)
    env = _env(QUEUE, **EVERY_DRAW)
    env.reset(seed=1)
    st = env.scenarios[0].start
    ego = env.physics.ego()
    assert len(tries) == START_DRAWS
    assert (ego.x, ego.y, ego.speed) == pytest.approx((st.x, st.y, st.speed), abs=1e-9)
    assert env.scenario is env.scenarios[0] and env.time_step() == st.time_step
