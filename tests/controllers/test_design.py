"""Offline PID design (controllers/design.py and its parts) on plants with known parameters.

The checks recompute the figures with python-control's own interconnection (feedback, products
of transfer functions, stability_margins, step_info) rather than trusting the module's
polynomials, and step the real discrete law of controllers/pid.py against the sampled plant.
"""

import math

import control as ct
import numpy as np
import pytest

from hrl_mujoco.controllers.design import (
    Design,
    InfeasibleSpec,
    design_heading_loop,
    design_speed_loop,
)
from hrl_mujoco.controllers.identification import FOPDTFit, SteeringFit, combine_fits
from hrl_mujoco.controllers.loops import closed_loop
from hrl_mujoco.controllers.pid import PID
from hrl_mujoco.controllers.plants import PADE_ORDER, heading_plant, speed_plant
from hrl_mujoco.controllers.responses import (
    discretise,
    predict_step_response,
    simulate_discrete_pid,
)
from hrl_mujoco.controllers.specs import HeadingSpec, SpeedSpec

DT = 0.05  # s, control period
SPEED_FIT = FOPDTFit(K=2.5, tau=3.0, theta=0.1, rms_error=0.0, normalized_rms=0.0)
STEER_FIT = SteeringFit(L=2.8, tau=0.15, theta=0.05, rms_error=0.0, normalized_rms=0.0)
SPEEDS = (3.0, 8.0)  # m/s, the slowest and fastest: the heading design must hold over both
# A 0.3 m/s step keeps the pedal (nearly) inside its limits: the linear prediction holds.
SMALL_STEP = SpeedSpec(step_size=0.3, settling_time_s=3.0, overshoot_pct=5.0)


@pytest.fixture(scope="module")
def speed_design() -> Design:
    return design_speed_loop(SPEED_FIT, SMALL_STEP, dt=DT, output_limits=(-1.0, 1.0))


@pytest.fixture(scope="module")
def heading_design() -> Design:
    return design_heading_loop(STEER_FIT, SPEEDS, HeadingSpec(), dt=DT)


def controller_tfs(gains):
    """C_r (reference path) and C_y (measurement path) built with python-control arithmetic."""
    s = ct.tf("s")
    c_r = gains.kp + gains.ki / s
    c_y = c_r + (gains.kd * s / (gains.derivative_filter * s + 1) if gains.kd > 0 else 0)
    return c_r, c_y


def check_loop(gains, plant, spec, horizon):
    """Figures of one loop by python-control alone; returns (step_info, gm, pm)."""
    c_r, c_y = controller_tfs(gains)
    # The module's closed loop equals python-control's interconnection (away from s = 0,
    # where feedback() leaves an unreduced pole-zero pair).
    w = 1j * np.array([0.05, 0.5, 2.0, 10.0])
    y_r, u_r = closed_loop(gains, plant)
    np.testing.assert_allclose(y_r(w), (ct.feedback(plant, c_y) * c_r)(w), rtol=1e-6)
    np.testing.assert_allclose(u_r(w), (c_r * ct.feedback(1, plant * c_y))(w), rtol=1e-6)
    gm, pm, *_ = ct.stability_margins(plant * c_y)
    info = ct.step_info(y_r, T=np.linspace(0.0, horizon, 2001))
    return info, gm, pm


def test_plants_carry_dead_time_plus_half_the_control_period():
    w = np.array([0.1, 1.0, 3.0])  # rad/s, well inside the Pade approximation's range
    g = speed_plant(SPEED_FIT, dt=DT)(1j * w)
    exact = 2.5 * np.exp(-1j * w * (0.1 + DT / 2)) / (3.0j * w + 1)
    np.testing.assert_allclose(g, exact, rtol=1e-4)
    h = heading_plant(STEER_FIT, 5.0, dt=DT)(1j * w)
    exact = (5.0 / 2.8) * np.exp(-1j * w * (0.05 + DT / 2)) / (1j * w * (0.15j * w + 1))
    np.testing.assert_allclose(h, exact, rtol=1e-4)


def test_a_dead_time_a_rounding_error_above_zero_is_none():
    # A fit whose dead time ends at its bound of 0 can land 1e-17 s above it (tune-pid's
    # speed fits of the default car do, by how much depending on the CPU). Pade-approximated,
    # its poles near -1e17 overflowed the discretisation to NaN, which the design's max()
    # passed over as met; taken as no delay, the bare plant is a first-order lag.
    fit = FOPDTFit(K=188.5, tau=79.0, theta=8.7e-17, rms_error=0.0, normalized_rms=0.0)
    zero = FOPDTFit(K=188.5, tau=79.0, theta=0.0, rms_error=0.0, normalized_rms=0.0)
    for a, b in zip((speed_plant(fit, 0.0).num, speed_plant(fit, 0.0).den),
                    (speed_plant(zero, 0.0).num, speed_plant(zero, 0.0).den)):
        np.testing.assert_array_equal(a[0][0], b[0][0])
    A, B, C = discretise(speed_plant(fit, 0.0), DT)
    assert np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))
    assert float(A[0, 0]) == pytest.approx(math.exp(-DT / 79.0), rel=1e-12)
    # A real dead time, however short next to the control period, is still modelled.
    assert speed_plant(FOPDTFit(2.5, 3.0, 1e-3, 0.0, 0.0), 0.0).den[0][0].size == 2 + PADE_ORDER


def test_speed_design_meets_its_spec_checked_by_python_control(speed_design):
    d = speed_design
    assert d.meets_spec and d.failures == ()
    info, gm, pm = check_loop(d.gains, speed_plant(SPEED_FIT, DT), SMALL_STEP, 12.0)
    assert info["Overshoot"] <= SMALL_STEP.overshoot_pct
    assert info["SettlingTime"] <= SMALL_STEP.settling_time_s
    assert pm >= 45.0 and gm >= 2.0
    assert d.phase_margin_deg == pytest.approx(pm, rel=1e-6)
    assert d.gain_margin == pytest.approx(gm, rel=1e-6)
    assert d.settling_time_s == pytest.approx(info["SettlingTime"], abs=0.05)
    # Within the pedal limits after 0.5 s for a +0.3 m/s step (and, by symmetry, -0.3).
    pred = predict_step_response(d.gains, speed_plant(SPEED_FIT, DT), step=0.3, t_end=12.0)
    late = pred.t >= 0.5
    assert np.all(np.abs(pred.u[late]) <= 1.0 + 1e-9)
    assert pred.u[-1] == pytest.approx(0.3 / 2.5, rel=0.01)  # steady pedal = step / K
    assert d.gains.output_min == -1.0 and d.gains.output_max == 1.0
    assert d.gains.kp > 0 and d.gains.ki > 0


@pytest.mark.slow
def test_speed_design_is_robust_over_several_fits():
    # The same car at two speeds: a slower plant at low speed (less drag).
    fits = combine_fits([SPEED_FIT, FOPDTFit(2.5, 6.0, 0.1, 0.0, 0.0)])
    # One PI(D) for both plants gets a looser settling spec (4 s) than one plant alone. A
    # 0.1 m/s step keeps the pedal inside its limits (no discrete-law checks: a quicker test).
    spec = SpeedSpec(step_size=0.1, settling_time_s=4.0)
    d = design_speed_loop(fits, spec, dt=DT)
    assert d.meets_spec and len(d.reports) == 2
    for fit in fits.fits:
        info, gm, pm = check_loop(d.gains, speed_plant(fit, DT), spec, 16.0)
        assert info["Overshoot"] <= spec.overshoot_pct
        assert info["SettlingTime"] <= spec.settling_time_s
        assert pm >= 45.0 and gm >= 2.0


def test_speed_design_is_deterministic(speed_design):
    again = design_speed_loop(SPEED_FIT, SMALL_STEP, dt=DT, output_limits=(-1.0, 1.0))
    assert again.gains == speed_design.gains
    assert again.reports == speed_design.reports


@pytest.mark.slow
def test_saturating_speed_design_holds_for_the_clipped_discrete_law():
    # A 1 m/s step asks for more pedal than there is at first; the spec allows that for
    # 0.5 s, and the clipped law (not only the linear prediction) must then still settle.
    d = design_speed_loop(SPEED_FIT, SpeedSpec(), dt=DT)
    assert d.meets_spec
    r = d.reports[0]
    assert r.saturates and r.peak_control > 1.0 and r.peak_control_after <= 1.0
    assert r.discrete_step_info["SettlingTime"] <= SpeedSpec().settling_time_s
    assert r.discrete_step_info["Overshoot"] <= SpeedSpec().overshoot_pct


def test_heading_design_meets_its_spec_at_every_speed(heading_design):
    d = heading_design
    spec = HeadingSpec()
    assert d.meets_spec and len(d.reports) == len(SPEEDS)
    for v in SPEEDS:
        info, gm, pm = check_loop(d.gains, heading_plant(STEER_FIT, v, DT), spec, 8.0)
        assert info["Overshoot"] <= spec.overshoot_pct, v
        assert info["SettlingTime"] <= spec.settling_time_s, v
        assert pm >= spec.phase_margin_deg and gm >= spec.gain_margin, v
    assert d.phase_margin_deg >= 45.0
    assert d.gain_crossover_rad_s > 0
    assert d.peak_control <= 0.5  # steering stays inside +/- 0.5 rad for a 0.1 rad step


def test_impossible_spec_raises_with_the_best_design():
    spec = SpeedSpec(settling_time_s=0.01)  # 10 ms to reach 1 m/s with a 0.2 pedal
    with pytest.raises(InfeasibleSpec) as caught:
        design_speed_loop(SPEED_FIT, spec, dt=DT, output_limits=(-0.2, 0.2))
    exc = caught.value
    assert isinstance(exc, ValueError)
    assert isinstance(exc.design, Design) and not exc.design.meets_spec
    assert exc.design.gains.output_min == -0.2 and exc.design.gains.kp > 0
    assert any("settling time" in f for f in exc.failures)
    assert "settling time" in str(exc) and "by" in str(exc)


def run_discrete_pid(gains, bare_plant, step, t_end):
    """controllers.pid.PID at DT against the plant sampled with a zero-order hold."""
    sysd = ct.c2d(ct.ss(bare_plant), DT, method="zoh")
    A, B, C = (np.asarray(m) for m in (sysd.A, sysd.B, sysd.C))
    pid, x = PID(gains, DT), np.zeros((A.shape[0], 1))
    t = np.arange(0.0, t_end + DT / 2, DT)
    y = np.zeros(t.size)
    for k in range(t.size):
        y[k] = (C @ x).item()
        x = A @ x + B * pid(step, y[k])
    return t, y


@pytest.mark.parametrize("loop", ["speed", "heading"])
def test_discrete_pid_law_settles_like_the_python_control_prediction(
    loop, speed_design, heading_design
):
    if loop == "speed":
        d, step = speed_design, SMALL_STEP.step_size
        plant, bare = speed_plant(SPEED_FIT, DT), speed_plant(SPEED_FIT, 0.0)
    else:
        d, step = heading_design, HeadingSpec().step_size
        plant, bare = heading_plant(STEER_FIT, 8.0, DT), heading_plant(STEER_FIT, 8.0, 0.0)
    t_end = d.horizon_s
    pred = predict_step_response(d.gains, plant, step=step, t_end=t_end)
    t, y = run_discrete_pid(d.gains, bare, step, t_end)
    ts_pred = ct.step_info(pred.y, pred.t, yfinal=step)["SettlingTime"]
    ts_disc = ct.step_info(y, t, yfinal=step)["SettlingTime"]
    assert math.isfinite(ts_pred) and math.isfinite(ts_disc)
    assert ts_disc == pytest.approx(ts_pred, rel=0.25)
    assert y[-1] == pytest.approx(step, rel=0.02)
    # The discrete law the tuning validates with agrees with this independent loop.
    own = simulate_discrete_pid(d.gains, bare, step=step, t_end=t_end, dt=DT)
    np.testing.assert_allclose(own.y[: t.size], y, atol=1e-9)
