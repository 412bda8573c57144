"""The MPC on a curved lane's frame (controllers/curved_path.py) against known answers."""

import math

import numpy as np
import pytest

from hrl_mujoco.controllers.curved_path import FrenetPath
from hrl_mujoco.controllers.gains import load_gains
from hrl_mujoco.controllers.mpc import (
    IdentifiedCar,
    MPCLimits,
    MPCTracker,
    MPCWeights,
    TrackingMPC,
    models_from_provenance,
)
from hrl_mujoco.controllers.tracking import LanePath
from hrl_mujoco.envs.config import ScenarioConfig

DT = 0.05
CFG = ScenarioConfig()
LIMITS = MPCLimits(steer=0.6, steer_rate=3.0, accel=2.0, decel=3.5, jerk=4.0)
WEIGHTS = MPCWeights(CFG.mpc.weight_lateral, CFG.mpc.weight_heading, CFG.mpc.weight_steer,
                     CFG.mpc.weight_steer_rate, CFG.mpc.weight_speed, CFG.mpc.weight_accel,
                     CFG.mpc.weight_jerk)


@pytest.fixture(scope="module")
def models():
    return models_from_provenance(load_gains().provenance, cg_to_rear=1.35, brake_gain=13.0)


@pytest.fixture(scope="module")
def mpc(models):
    return TrackingMPC(*models, WEIGHTS, LIMITS, DT, 30)


def test_straight_centre_line_gives_the_lane_path_qps_to_the_bit(mpc):
    """kappa = 0: the FrenetPath's QPs (Hessian, linear cost, constraint rows and bounds) and
    commands are the LanePath's, element for element, mid lane change and off the path."""
    path = LanePath(5.0, 0.2, 17.0, 3.5)
    flat = FrenetPath(path, np.array([0.0, 50.0, 120.0]), np.zeros(3))
    v_ref, a_ref = np.linspace(6.0, 7.0, 30), np.full(30, 0.4)
    for pose in ((9.0, 1.1, 0.21), (2.0, -0.3, -0.05), (15.5, 3.3, 0.02)):
        state = (*pose, 6.2, 0.05, 0.3, 0.04)
        a = mpc.solve(*state, path, v_ref, a_ref)
        lat_a, lon_a = mpc.lateral.problem(), mpc.longitudinal.problem()
        b = mpc.solve(*state, flat, v_ref, a_ref)
        lat_b, lon_b = mpc.lateral.problem(), mpc.longitudinal.problem()
        assert a.ok and b.ok
        for x, y in zip(lat_a + lon_a, lat_b + lon_b, strict=True):
            assert np.array_equal(x, y)
        assert (a.steer, a.accel) == (b.steer, b.accel)
        assert np.array_equal(a.predicted, b.predicted)


def test_offset_path_on_a_circle_has_the_parallel_curve_geometry():
    """A constant offset d on a centre line of curvature k is a circle of curvature
    k / (1 - k d), at zero heading to the centre line, whose arc length per metre of s is
    1 - k d."""
    k, d = 0.05, 1.5
    path = FrenetPath(LanePath(0.0, d, 0.0, d), np.array([0.0, 500.0]), np.array([k, k]))
    distances = np.full(10, 0.85)
    x_on, e, s, d_r, heading, kappa = path.horizon(3.0, d + 0.2, distances)
    assert x_on == 3.0 and e == pytest.approx(0.2, abs=1e-12)
    assert np.allclose(d_r, d) and np.allclose(heading, 0.0)
    assert np.allclose(kappa, k / (1.0 - k * d), rtol=1e-12)
    assert np.allclose(np.diff(s), 0.85 / (1.0 - k * d), rtol=1e-12)


def drive_arc(mpc, models, path, radius, speed, seconds):
    """The tracker on the identified plants around a left-hand circle of ``radius`` (the
    lane's centre line, from the origin heading +x); the offsets from it per period [m]."""
    tracker = MPCTracker(mpc, DT, 1.5, 3.0, 2.5, 0.8, 4.0)
    tracker.reset(speed)
    tracker.set_target(path, speed)
    car = IdentifiedCar(*models, speed=speed)
    offsets = []
    for _ in range(round(seconds / DT)):
        angle = math.atan2(car.x, radius - car.y)
        s, d = radius * angle, radius - math.hypot(car.x, car.y - radius)
        theta = (car.yaw - angle + math.pi) % (2.0 * math.pi) - math.pi
        car.step(*tracker(s, d, theta, car.speed), DT)
        offsets.append(radius - math.hypot(car.x, car.y - radius))
    assert tracker.fallbacks == 0
    return np.array(offsets)


def test_constant_curvature_arc_is_held_within_5_mm(mpc, models):
    """R = 25 m at 8 m/s (2.6 m/s^2 lateral): after 5 s the offset from the arc stays below
    5 mm (measured 1.8 mm); the same MPC on the LanePath alone (the curvature left out of
    its model) settles 8 cm outside it."""
    radius, speed = 25.0, 8.0
    centre = LanePath(0.0, 0.0, 0.0, 0.0)
    arc = FrenetPath(centre, np.array([0.0, 1000.0]), np.full(2, 1.0 / radius))
    curved = drive_arc(mpc, models, arc, radius, speed, 10.0)
    assert np.abs(curved[round(5.0 / DT):]).max() < 0.005
    straight = drive_arc(mpc, models, centre, radius, speed, 10.0)
    assert np.abs(straight[round(5.0 / DT):]).min() > 0.05


def test_steer_bias_is_the_steady_steer_on_the_path(mpc):
    """On the centre line with the wheels at the bias, the path's steering plus the bias
    (0.03 rad here, on a straight lane) is the command that holds it; without the bias the
    MPC steers back towards 0."""
    path = FrenetPath(LanePath(0.0, 0.0, 0.0, 0.0), np.array([0.0, 500.0]), np.zeros(2))
    v = np.full(30, 10.0)
    path.steer_bias = 0.03
    held = mpc.solve(0.0, 0.0, 0.0, 10.0, 0.03, 0.0, 0.03, path, v, np.zeros(30))
    assert held.ok and held.steer == pytest.approx(0.03, abs=1e-6)
    path.steer_bias = 0.0
    back = mpc.solve(0.0, 0.0, 0.0, 10.0, 0.03, 0.0, 0.03, path, v, np.zeros(30))
    assert back.ok and back.steer < 0.03 - 0.005


def test_lateral_accel_band_bounds_the_steering_at_speed(mpc):
    """At 25 m/s, 0.9 m right of a straight centre line: with a band of 4 m/s^2 the first
    steering command stays within atan(L 4 / 25^2) of the path's (0), where without it the
    MPC steers more than twice that."""
    path = FrenetPath(LanePath(0.0, -0.9, 0.0, 0.0), np.array([0.0, 500.0]), np.zeros(2))
    v = np.full(30, 25.0)
    free = mpc.solve(0.0, -0.9, 0.0, 25.0, 0.0, 0.0, 0.0, path, v, np.zeros(30))
    path.lateral_accel_max = 4.0
    banded = mpc.solve(0.0, -0.9, 0.0, 25.0, 0.0, 0.0, 0.0, path, v, np.zeros(30))
    bound = math.atan(mpc.steering.L * 4.0 / 25.0 ** 2)
    assert free.ok and banded.ok
    assert free.steer > 2.0 * bound
    assert 0.5 * bound < banded.steer <= bound + 1e-9
    # The held command beyond the band: the band widens to what the rate limit can reach.
    far = mpc.solve(0.0, -0.9, 0.0, 25.0, 0.2, 0.0, 0.2, path, v, np.zeros(30))
    assert far.ok and far.steer == pytest.approx(0.2 - LIMITS.steer_rate * DT, abs=1e-6)
