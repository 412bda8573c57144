"""The closed-loop planning score's metrics on hand-made traces and collisions."""

import numpy as np
import pytest

from hrl_mujoco.eval.planner_score import (
    CollisionGeometry,
    EgoTrace,
    RouteProgress,
    at_fault,
    collision_kind,
    collision_multiplier,
    comfort_ok,
    comfort_signals,
    driving_direction_multiplier,
    episode_score,
    making_progress_multiplier,
    max_against_lane,
    progress_ratio,
    savgol_derivative,
    set_summary,
    speed_limit_score,
    ttc_score,
)

DT = 0.1


def trace_of(t, x, y=None, yaw=None, speed=None, lane_heading=None, speed_limit=None):
    t = np.asarray(t, dtype=float)
    zeros = np.zeros_like(t)
    if speed is None:
        speed = np.gradient(np.asarray(x, dtype=float), t)
    return EgoTrace(t=t, x=np.asarray(x, dtype=float),
                    y=zeros if y is None else np.asarray(y, dtype=float),
                    yaw=zeros if yaw is None else np.asarray(yaw, dtype=float),
                    speed=np.asarray(speed, dtype=float),
                    lane_heading=zeros if lane_heading is None else np.asarray(lane_heading),
                    speed_limit=None if speed_limit is None else np.asarray(speed_limit))


def cruise(seconds=10.0, speed=10.0, **kwargs):
    t = np.arange(0.0, seconds + 1e-9, DT)
    return trace_of(t, speed * t, speed=np.full_like(t, speed), **kwargs)


def contact(other_x, other_y, *, ego_yaw=0.0, ego_speed=10.0, other_speed=10.0, other_yaw=0.0,
            other_static=False, ego_in_lane=True):
    return CollisionGeometry(ego_x=0.0, ego_y=0.0, ego_yaw=ego_yaw, ego_speed=ego_speed,
                             ego_length=4.5, ego_width=1.8, other_x=other_x, other_y=other_y,
                             other_yaw=other_yaw, other_speed=other_speed, other_length=4.5,
                             other_width=1.8, other_static=other_static, ego_in_lane=ego_in_lane)


# ---------------------------------------------------------------- at fault


def test_ego_rear_ending_a_slower_car_is_at_fault_and_zeroes_the_score():
    c = contact(4.4, 0.0, ego_speed=10.0, other_speed=5.0)
    assert collision_kind(c) == "front" and at_fault(c)
    assert collision_multiplier(at_fault(c), c.other_static) == 0.0


def test_struck_from_behind_within_its_lane_is_not_at_fault():
    c = contact(-4.4, 0.0, ego_speed=5.0, other_speed=10.0)
    assert collision_kind(c) == "rear" and not at_fault(c)
    assert collision_multiplier(at_fault(c), c.other_static) == 1.0


def test_reversing_into_the_car_behind_is_at_fault():
    c = contact(-4.4, 0.0, ego_speed=-2.0, other_speed=1.0)
    assert collision_kind(c) == "front" and at_fault(c)


def test_side_swipe_while_changing_lanes_is_at_fault_and_within_the_lane_is_not():
    changing = contact(-0.5, 1.75, ego_yaw=0.1, ego_in_lane=False)
    assert collision_kind(changing) == "side" and at_fault(changing)
    keeping = contact(-0.5, 1.75, ego_yaw=0.1, ego_in_lane=True)
    assert collision_kind(keeping) == "side" and not at_fault(keeping)


def test_driving_into_a_parked_obstacle_is_at_fault_with_half_the_score():
    c = contact(4.4, 0.0, other_speed=0.0, other_static=True)
    assert collision_kind(c) == "other_standing" and at_fault(c)
    assert collision_multiplier(at_fault(c), c.other_static) == 0.5


def test_a_standing_ego_is_never_at_fault():
    c = contact(4.4, 0.0, ego_speed=0.0, other_speed=0.0, other_static=True)
    assert collision_kind(c) == "ego_standing" and not at_fault(c)


# ---------------------------------------------------------------- multipliers


def test_reversing_seven_metres_within_a_second_gives_direction_zero():
    t = np.arange(0.0, 4.0 + 1e-9, DT)
    x = np.where(t < 1.0, 0.0, np.where(t < 2.0, -7.0 * (t - 1.0), -7.0))
    trace = trace_of(t, x)
    assert max_against_lane(trace) == pytest.approx(7.0)
    assert driving_direction_multiplier(trace) == 0.0


@pytest.mark.parametrize(("back", "multiplier"), [(1.5, 1.0), (4.0, 0.5), (7.0, 0.0)])
def test_direction_multiplier_steps_at_two_and_six_metres(back, multiplier):
    t = np.arange(0.0, 3.0 + 1e-9, DT)
    trace = trace_of(t, -back * np.clip(t - 1.0, 0.0, 1.0))
    assert driving_direction_multiplier(trace) == multiplier


def test_driving_against_a_lane_that_points_the_other_way_counts_as_reversing():
    trace = cruise(3.0, 8.0, lane_heading=np.full(31, np.pi))
    assert driving_direction_multiplier(trace) == 0.0
    assert driving_direction_multiplier(cruise(3.0, 8.0, lane_heading=np.full(31, np.nan))) == 1.0


def test_making_progress_needs_a_fifth_of_the_route():
    assert making_progress_multiplier(0.19) == 0.0
    assert making_progress_multiplier(0.2) == 1.0
    assert making_progress_multiplier(None) == 1.0


# ---------------------------------------------------------------- weighted metrics


def test_progress_ratio_against_the_route_to_the_goal():
    assert progress_ratio(RouteProgress(route_length=100.0, driven=50.0)) == 0.5
    assert progress_ratio(RouteProgress(route_length=100.0, driven=0.0)) == 0.02  # 2 m floor
    assert progress_ratio(RouteProgress(route_length=1.0, driven=0.0)) == 1.0
    assert progress_ratio(RouteProgress(route_length=None, driven=30.0)) is None


def test_ttc_within_bound_at_095_seconds():
    assert ttc_score(0.94) == 0.0
    assert ttc_score(0.95) == 1.0
    assert ttc_score(None) == 1.0 and ttc_score(float("nan")) == 1.0


def test_speed_limit_score_falls_with_the_integral_of_the_overspeed():
    n = 101
    assert speed_limit_score(cruise(10.0, 10.0)) == 1.0  # no limit known
    assert speed_limit_score(cruise(10.0, 10.0, speed_limit=np.full(n, 12.0))) == 1.0
    assert speed_limit_score(cruise(10.0, 10.0, speed_limit=np.full(n, 10.0 - 2.23))) \
        == pytest.approx(0.0)
    half = np.full(n, 10.0 - 1.115)
    assert speed_limit_score(cruise(10.0, 10.0, speed_limit=half)) == pytest.approx(0.5)
    unknown = np.where(np.arange(n) < 50, np.nan, 10.0 - 2.23)
    assert speed_limit_score(cruise(10.0, 10.0, speed_limit=unknown)) == pytest.approx(0.5)


def test_savgol_derivative_is_exact_on_a_quadratic():
    t = np.arange(0.0, 3.0, DT)
    y = 1.0 + 2.0 * t + 0.75 * t**2
    assert np.allclose(savgol_derivative(y, DT, 9), 2.0 + 1.5 * t)
    assert np.allclose(savgol_derivative(y, DT, 5, order=3, deriv=2), 1.5)


def test_savgol_derivative_matches_scipys_filter():
    signal = pytest.importorskip("scipy.signal")
    y = np.random.default_rng(0).normal(size=40)
    for window, order, deriv in ((5, 2, 1), (15, 2, 1), (5, 3, 2)):
        expected = signal.savgol_filter(y, window, order, deriv=deriv, delta=DT, mode="interp")
        assert np.allclose(savgol_derivative(y, DT, window, order, deriv), expected)


def test_a_constant_speed_trace_is_comfortable():
    trace = cruise(10.0, 15.0)
    assert comfort_ok(trace)
    assert all(np.allclose(v, 0.0) for v in comfort_signals(trace).values())


def test_braking_at_five_metres_per_second_squared_is_not_comfortable():
    t = np.arange(0.0, 3.0 + 1e-9, DT)
    hard = trace_of(t, 20.0 * t - 2.5 * t**2, speed=20.0 - 5.0 * t)
    assert np.allclose(comfort_signals(hard)["lon_acceleration"], -5.0)
    assert not comfort_ok(hard)
    gentle = trace_of(t, 20.0 * t - 1.5 * t**2, speed=20.0 - 3.0 * t)
    assert comfort_ok(gentle)


def test_a_tight_fast_turn_is_not_comfortable():
    t = np.arange(0.0, 3.0 + 1e-9, DT)
    turn = trace_of(t, 10.0 * t, yaw=0.5 * t, speed=np.full_like(t, 10.0))
    signals = comfort_signals(turn)
    assert np.allclose(signals["yaw_rate"], 0.5) and np.allclose(signals["lat_acceleration"], 5.0)
    assert not comfort_ok(turn)


# ---------------------------------------------------------------- the score


def test_a_clean_episode_with_full_progress_scores_100():
    trace = cruise(10.0, 10.0, speed_limit=np.full(101, 15.0))
    s = episode_score(trace, None, RouteProgress(100.0, 100.0), True, 5.0)
    assert s["score"] == pytest.approx(100.0)
    assert s["progress"] == 1.0 and s["direction_ok"] and s["comfort_ok"]
    assert not s["at_fault"] and s["drivable_area_ok"] and s["min_ttc_s"] == 5.0


def test_score_is_the_multipliers_times_the_weighted_mean():
    trace = cruise(10.0, 10.0)
    half = episode_score(trace, None, RouteProgress(100.0, 50.0), True, 0.5)
    assert half["score"] == pytest.approx(100.0 * (5 * 0.5 + 5 * 0 + 4 + 2) / 16)
    parked = contact(4.4, 0.0, other_speed=0.0, other_static=True)
    hit = episode_score(trace, parked, RouteProgress(100.0, 100.0), True, 5.0)
    assert hit["at_fault"] and hit["score"] == pytest.approx(50.0)
    off = episode_score(trace, None, RouteProgress(100.0, 100.0), False, 5.0)
    assert off["score"] == 0.0
    stuck = episode_score(trace, None, RouteProgress(100.0, 10.0), True, 5.0)
    assert stuck["score"] == 0.0 and stuck["ego_is_making_progress"] == 0.0


def test_without_a_goal_position_progress_leaves_the_mean():
    s = episode_score(cruise(10.0, 10.0), None, RouteProgress(None, 0.0), True, 0.5)
    assert s["progress"] is None
    assert s["score"] == pytest.approx(100.0 * (5 * 0 + 4 + 2) / 11)
    reached = episode_score(cruise(10.0, 10.0), None, RouteProgress(None, 0.0), True, 5.0,
                            goal_reached=True)
    assert reached["progress"] == 1.0 and reached["score"] == pytest.approx(100.0)


def test_set_summary_counts_endings_and_at_fault_collisions_per_family():
    rows = [{"termination": "goal", "score": 100.0, "at_fault": False, "family": "a"},
            {"termination": "collision", "score": 0.0, "at_fault": True, "family": "a"},
            {"termination": "collision", "score": 80.0, "at_fault": False, "family": "b"},
            {"termination": "physics", "score": 0.0, "at_fault": False, "family": "b"}]
    s = set_summary(rows, by="family")
    assert s["episodes"] == 4 and s["mean_score"] == 45.0 and s["at_fault_collisions"] == 1
    assert s["endings"] == {"goal": 1, "collision": 2, "off_road": 0, "loss_of_control": 0,
                            "timeout": 0, "physics": 1}
    assert s["groups"]["a"]["mean_score"] == 50.0 and s["groups"]["b"]["at_fault_collisions"] == 0
    assert set_summary([])["mean_score"] is None
