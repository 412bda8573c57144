"""The PID law against its specification, waypoint tracking geometry, and the gains file."""

import itertools
import json
import math

import pytest

from hrl_mujoco.base.files import json_safe, write_json
from hrl_mujoco.controllers.gains import GainsError, gains_to_dict, load_gains
from hrl_mujoco.controllers.pid import PID, PIDGains
from hrl_mujoco.controllers.tracking import (
    LanePath,
    SideslipEstimate,
    SpeedReference,
    smoothstep5,
)


def test_proportional_and_integral_terms():
    pid = PID(PIDGains(kp=2.0, ki=1.0, output_min=-10, output_max=10), dt=0.1)
    assert pid(1.0, 0.0) == pytest.approx(2.0)  # integral starts at zero
    assert pid(1.0, 0.0) == pytest.approx(2.0 + 0.1)  # then grows by ki * e * dt


def test_derivative_acts_on_measurement_so_a_setpoint_step_gives_no_kick():
    pid = PID(PIDGains(kp=0.0, kd=1.0, output_min=-10, output_max=10), dt=0.1)
    pid(0.0, 0.0)
    assert pid(5.0, 0.0) == 0.0  # reference jumped, measurement did not
    assert pid(5.0, 0.1) == pytest.approx(-1.0)  # measurement rising at 1/s


def test_anti_windup_stops_integrating_while_saturated():
    pid = PID(PIDGains(kp=1.0, ki=10.0, output_min=-1, output_max=1), dt=0.1)
    for _ in range(100):
        assert pid(5.0, 0.0) <= 1.0
    assert pid.integral < 1.0  # a naive integrator would hold 10 * 5 * 10 = 500
    # Once the error reverses, the output leaves saturation at once.
    assert pid(0.0, 2.0) < 0.0


def test_rate_limit_bounds_output_change_per_period():
    pid = PID(PIDGains(kp=100.0, output_min=-1, output_max=1, rate_limit=2.0), dt=0.05)
    assert pid(1.0, 0.0) == pytest.approx(0.1)
    assert pid(1.0, 0.0) == pytest.approx(0.2)


def test_speed_reference_respects_accel_decel_and_jerk_limits():
    dt = 0.05
    ref = SpeedReference(max_accel=2.0, max_decel=3.0, dt=dt, max_jerk=2.5)
    ref.reset(0.0)
    up = [ref(5.0) for _ in range(200)]
    down = [ref(0.0) for _ in range(200)]
    v = [0.0, *up, *down]
    a = [(v2 - v1) / dt for v1, v2 in itertools.pairwise(v)]
    jerk = [(a2 - a1) / dt for a1, a2 in itertools.pairwise(a)]
    assert max(a) <= 2.0 + 1e-9 and min(a) >= -3.0 - 1e-9
    # The jerk limit holds except for the final snap onto the target (tiny accel there).
    assert sorted(abs(j) for j in jerk)[-3] <= 2.5 + 1e-6
    assert up[-1] == 5.0 and down[-1] == 0.0 and max(up) <= 5.0


def test_lane_change_path_is_a_smooth_blend():
    path = LanePath(x_start=0.0, y_start=0.0, x_end=12.0, y_end=3.5)
    assert path.y_at(-1.0) == 0.0 and path.y_at(12.0) == 3.5 and path.y_at(30.0) == 3.5
    assert path.y_at(6.0) == pytest.approx(1.75)
    eps = 1e-4  # zero slope at both ends
    assert (smoothstep5(eps) - smoothstep5(0.0)) / eps < 1e-6
    assert (smoothstep5(1.0) - smoothstep5(1 - eps)) / eps < 1e-6


def test_committed_gains_load():
    gains = load_gains()
    assert gains.longitudinal.kp > 0 and gains.lateral.output_max <= 0.6


def write(tmp_path, data):
    path = tmp_path / "gains.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


GOOD = {"longitudinal": {"kp": 1.0}, "lateral": {"kp": 1.0}}


@pytest.mark.parametrize("data, fragment", [
    ("{not json", "not valid JSON"),
    ({"longitudinal": {"kp": 1.0}}, "missing field 'lateral'"),
    ({**GOOD, "lateral": {"kp": -1.0}}, "'lateral.kp' must be >= 0"),
    ({**GOOD, "lateral": {"kp": 1.0, "ki": float("nan")}}, "'lateral.ki' must be finite"),
    ({**GOOD, "longitudinal": {"kp": "big"}}, "'longitudinal.kp' must be a number"),
    ({**GOOD, "longitudinal": {"kp": 1.0, "kq": 2}}, "unknown field 'longitudinal.kq'"),
])
def test_bad_gains_files_name_the_file_and_field(tmp_path, data, fragment):
    path = write(tmp_path, data)
    with pytest.raises(GainsError, match=fragment) as exc:
        load_gains(path)
    assert str(path) in str(exc.value)


def test_missing_gains_file(tmp_path):
    with pytest.raises(GainsError, match="not found"):
        load_gains(tmp_path / "none.json")


def test_gains_round_trip(tmp_path):
    gains = load_gains()
    write_json(tmp_path / "copy.json", gains_to_dict(gains))
    again = load_gains(tmp_path / "copy.json")
    assert (again.longitudinal, again.lateral) == (gains.longitudinal, gains.lateral)
    assert again.provenance == json_safe(gains.provenance)  # JSON's null for an infinity
    assert math.isinf(load_gains(write(tmp_path, GOOD)).lateral.rate_limit)


def tracker(lookahead_min=4.0):
    from hrl_mujoco.controllers.tracking import WaypointTracker

    gains = load_gains()
    t = WaypointTracker(gains, 0.05, max_accel=1.5, max_decel=3.0, lookahead_time=0.8,
                        lookahead_min=lookahead_min, max_jerk=2.5)
    return t, gains


def test_tracker_on_its_path_at_its_speed_commands_nothing():
    t, _ = tracker()
    t.reset(speed=4.0)
    t.set_target(LanePath(0.0, 0.0, 0.0, 0.0), 4.0)
    steer, throttle, brake = t(10.0, 0.0, 0.0, 4.0)
    assert (steer, throttle, brake) == (0.0, 0.0, 0.0)


def test_tracker_steers_back_towards_the_path_and_brakes_to_hold():
    t, gains = tracker()
    t.reset(speed=4.0)
    t.set_target(LanePath(0.0, 0.0, 0.0, 0.0), 4.0)
    # 5 cm right of the lane centre: heading reference atan(0.05 / 4 m) to the left (the
    # look-ahead distance at 4 m/s is its 4 m minimum); the first command is kp times it.
    steer, _, _ = t(10.0, -0.05, 0.0, 4.0)
    assert steer == pytest.approx(gains.lateral.kp * math.atan2(0.05, 4.0), rel=1e-9)
    # 0.5 m off asks for more than the steering rate limit allows in one period.
    t.reset(speed=4.0)
    steer, _, _ = t(10.0, -0.5, 0.0, 4.0)
    assert steer == pytest.approx(gains.lateral.rate_limit * 0.05)
    # A zero target from walking pace: the reference eases down (jerk-limited, within 3 s),
    # then a car below 0.2 m/s is held on the full brake.
    t.reset(speed=0.1)
    t.set_target(LanePath(0.0, 0.0, 0.0, 0.0), 0.0)
    commands = [t(10.0, 0.0, 0.0, 0.1) for _ in range(60)]
    assert 0.0 < commands[0][2] < 0.1 and commands[-1][1:] == (0.0, 1.0)


def test_tracker_follows_the_lane_change_path_heading_ahead():
    t, gains = tracker()
    path = LanePath(0.0, 0.0, 12.0, 3.5)
    t.reset(speed=4.0)
    t.set_target(path, 4.0)
    # On the path at mid-change with the path's own heading: only the preview (0.3 s ahead)
    # differs from where the car is, so the command is the heading gain times that difference.
    x = 6.0
    yaw = math.atan(path.slope_at(x))
    steer, _, _ = t(x, path.y_at(x), yaw, 4.0)
    expected_ref = math.atan(path.slope_at(x + 0.3 * 4.0))
    assert steer == pytest.approx(gains.lateral.kp * (expected_ref - yaw), rel=1e-6)
    assert steer < 0.0  # past the middle the path straightens out: steer back right


def test_the_heading_loop_scheduled_on_speed_keeps_its_yaw_response_time():
    from hrl_mujoco.controllers.tracking import WaypointTracker

    gains = load_gains()

    def first_steer(speed, schedule):
        t = WaypointTracker(gains, 0.05, 1.5, 3.0, 0.8, 4.0, 2.5, heading_gain_speed=schedule)
        t.reset(speed=speed)
        t.set_target(LanePath(0.0, 0.0, 0.0, 0.0), speed)
        return t(10.0, 0.0, 0.01, speed)[0]  # 0.01 rad off the lane's heading, on its centre

    # Up to the schedule's speed the loop is the unscheduled one.
    assert first_steer(4.0, 4.5) == first_steer(4.0, 0.0)
    assert first_steer(4.5, 4.5) == first_steer(4.5, 0.0)
    # Above it the steering answer falls as 1 / speed, so the yaw rate it makes (v / L times
    # the steering) is the one at 4.5 m/s: at 27 m/s a sixth of the unscheduled steering.
    assert first_steer(27.0, 4.5) == pytest.approx(first_steer(27.0, 0.0) * 4.5 / 27.0, rel=1e-9)
    assert first_steer(27.0, 4.5) * 27.0 == pytest.approx(first_steer(4.5, 0.0) * 4.5, rel=1e-9)
    # Off by default (the lane-change task's gains run at their design speeds).
    assert WaypointTracker(gains, 0.05, 1.5, 3.0, 0.8, 4.0).heading_gain(30.0) == 1.0



def test_sideslip_estimate_settles_on_the_velocitys_angle_and_ignores_a_crawl():
    estimate = SideslipEstimate(0.05)
    for _ in range(20):  # ten time constants
        value = estimate(5.0, 0.5)
    assert value == pytest.approx(math.atan2(0.5, 5.0), rel=1e-6)
    assert SideslipEstimate(0.05)(0.3, 0.3) == 0.0


def _towards_a_stop(steps: int, dt: float, **limits) -> list[SpeedReference]:
    """Two speed references (6 m/s^2, comfort jerk 2.5 m/s^3, emergency jerk 20 m/s^3 and
    ``limits``), the second in an emergency, ``steps`` periods from 17 m/s towards 0."""
    refs = [SpeedReference(2.5, 6.0, dt, max_jerk=2.5, emergency_jerk=20.0, **limits)
            for _ in range(2)]
    refs[1].emergency = True
    for ref in refs:
        ref.reset(17.0)
    for _ in range(steps):
        for ref in refs:
            ref(0.0)
    return refs


def test_an_emergency_stop_builds_up_its_braking_at_the_emergency_jerk():
    dt = 0.05
    refs = _towards_a_stop(6, dt)  # 0.3 s
    assert refs[0].accel == pytest.approx(-6 * 2.5 * dt)  # the comfort jerk limit
    assert refs[1].accel == pytest.approx(-6.0)
    for _ in range(4):  # towards a higher target: the release keeps the comfort limit
        refs[1](17.0)
    assert refs[1].accel == pytest.approx(-6.0 + 4 * 2.5 * dt)
    # The emergency limit is at least the comfort one.
    assert SpeedReference(2.5, 6.0, dt, max_jerk=5.0, emergency_jerk=2.0).emergency_step \
        == pytest.approx(5.0 * dt)


def test_an_emergency_stop_brakes_up_to_the_emergency_decel_and_no_further():
    dt = 0.05
    refs = _towards_a_stop(20, dt, emergency_decel=9.0)  # 1 s
    assert refs[0].accel == pytest.approx(-20 * 2.5 * dt)  # comfort jerk, below max_decel
    assert refs[1].accel == pytest.approx(-9.0)
    for _ in range(40):
        refs[1](0.0)
    assert refs[1].value == 0.0 and refs[1].accel == 0.0  # stopped: settled
    # The emergency bound is at least max_decel; without one, max_decel.
    assert SpeedReference(2.5, 6.0, dt, emergency_decel=3.0).emergency_decel == 6.0
    assert SpeedReference(2.5, 6.0, dt).emergency_decel == 6.0
