"""The PID law against its specification, waypoint tracking geometry, and the gains file."""

import itertools
import json
import math

import pytest

from controllers.gains import GainsError, load_gains, save_gains
from controllers.pid import PID, PIDGains
from controllers.tracking import LanePath, SpeedReference, smoothstep5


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
    save_gains(gains, tmp_path / "copy.json")
    again = load_gains(tmp_path / "copy.json")
    assert again == gains
    assert math.isinf(load_gains(write(tmp_path, GOOD)).lateral.rate_limit)
