"""The design problem and its optimiser: the worst case over the plants of the ITAE of the
reference step (python-control ``step_response``), with exact penalties for overshoot,
settling time, phase and gain margin (``stability_margins``) and the actuator limits, refined
by scipy's Nelder-Mead from the best SIMC starting point.

Saturation. The spec lets the control leave its limits during the first
``saturation_free_after_s``; the linear prediction then promises a response the clipped actuator
cannot give (and the anti-windup of controllers/pid.py slows the recovery). So whenever the
linear control leaves the limits, the overshoot and settling specs must also hold for the
discrete law itself (controllers.pid.PID at dt, clipping and anti-windup included) against the
sampled plant, and the worse of the two ITAEs is minimised.

Deterministic throughout: fixed grids and starts, no randomness.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from .loop_figures import (
    SETTLING_BAND,
    STEP_INFO_KEYS,
    is_stable,
    late_error,
    limit_check,
    loop_margins,
    peak_overshoot,
    sample_overshoot,
    spec_failures,
    unit_step_info,
    worst_info,
)
from .loops import loop_polys, plant_polys
from .pid import PIDGains
from .responses import (
    REPORT_POINTS,
    discretise,
    run_discrete,
    time_grid,
    unit_step,
    unit_step_two_rates,
)
from .specs import LoopReport, LoopSpec

# Samples of a step response inside the optimiser (speed matters): over the transient (up to
# the settling spec) and over the tail (to 4 settling times).
_OPT_FAST_POINTS = 151
_OPT_SLOW_POINTS = 61
# The optimiser aims slightly inside the spec so that the finer report grid still passes;
# where it does not (a sharp peak between coarse samples), it aims further in and refines.
_SPEC_MARGIN = 0.03
_MARGIN_STEP = 0.05
_ATTEMPTS = 3
_PENALTY = 100.0  # weight of a relative spec violation against the normalised ITAE (~0.1)
_TI_MULTIPLIERS = (1.0, 4.0, 16.0, 64.0)  # integral times tried, x SIMC's Ti
_NEGLIGIBLE_TI = 100.0  # integral times beyond this many step horizons are reported as ki = 0
_TI_BOUND = 1000.0  # the longest integral time searched, in step horizons
_TD_MAX = 4.0  # largest derivative time, in units of the loop's dead time (plus lag)


def step_horizon(spec: LoopSpec) -> float:
    """Length [s] of the simulated step: 4 settling times (a slow tail shows), at least 1 s."""
    return max(4.0 * spec.settling_time_s, 1.0)


class DesignProblem:
    """The design problem: plants, spec, limits and the time grids of the step."""

    def __init__(self, plants, bare_plants, spec: LoopSpec, limits, dt: float,
                 rate_limit: float = math.inf):
        self.spec, self.limits, self.dt = spec, (float(limits[0]), float(limits[1])), dt
        # A rate-limited output leaves the linear regime on every step (the proportional kick):
        # the discrete law, rate limit included, is then always checked.
        self.rate_limit = rate_limit
        self.rate_limited = math.isfinite(rate_limit)
        self.polys_g = [plant_polys(p) for p in plants]
        self.discrete = [discretise(p, dt) for p in bare_plants]
        self.horizon = step_horizon(spec)
        self.n_discrete = round(self.horizon / dt) + 1
        self.T_discrete = np.arange(self.n_discrete) * dt
        # Fine over the transient (up to the settling spec), coarse over the tail.
        after = spec.saturation_free_after_s
        transient = min(spec.settling_time_s, self.horizon)
        self.T_fast = time_grid(transient, _OPT_FAST_POINTS, after if after <= transient else 0)
        self.T_slow = self.T_fast[-1] + time_grid(
            max(self.horizon - self.T_fast[-1], 1e-3), _OPT_SLOW_POINTS,
            after - self.T_fast[-1] if after > self.T_fast[-1] else 0)
        self.T = np.concatenate([self.T_fast, self.T_slow[1:]])
        self.margin = _SPEC_MARGIN  # how far inside the spec the optimiser aims, relative
        self.best_feasible: tuple[float, tuple[float, float, float]] | None = None

    def gains(self, kp: float, ki: float, kd: float) -> PIDGains:
        return PIDGains(kp=float(kp), ki=float(ki), kd=float(kd),
                        derivative_filter=self.spec.derivative_filter_s if kd > 0 else 0.0,
                        output_min=self.limits[0], output_max=self.limits[1],
                        rate_limit=self.rate_limit)

    def _signs(self, limits: dict[str, object]) -> list[float]:
        """Signs of the step to simulate discretely: those whose control clips; one of them
        when the limits are symmetric about the operating output (the other is its mirror)."""
        signs = list(limits["saturating"])
        lo, hi = self.limits
        op = self.spec.operating_output
        if len(signs) == 2 and math.isclose(hi - op, op - lo):
            return signs[:1]
        if not signs and self.rate_limited:
            return [1.0] if math.isclose(hi - op, op - lo) else [1.0, -1.0]
        return signs

    def discrete_unit_steps(self, gains: PIDGains, index: int, signs) -> list[np.ndarray]:
        """Unit-normalised responses of the discrete law to spec steps of the given signs."""
        out = []
        for sign in signs:
            step = sign * self.spec.step_size
            y, _ = run_discrete(gains, self.discrete[index], step, self.n_discrete, self.dt,
                                 self.spec.operating_output)
            out.append(y / step)
        return out

    def violations(self, fig: dict[str, float], margin: float) -> float:
        """Sum of relative spec violations (0 when met), the spec tightened by ``margin``."""
        s = self.spec
        return (
            max(0.0, fig["overshoot"] - s.overshoot_pct * (1 - margin)) / max(s.overshoot_pct, 1.0)
            + max(0.0, fig["late_error"] - SETTLING_BAND * (1 - margin)) / SETTLING_BAND
            + max(0.0, s.phase_margin_deg * (1 + margin) - fig["pm"]) / s.phase_margin_deg
            + max(0.0, s.gain_margin * (1 + margin) - fig["gm"]) / s.gain_margin
            + fig["excess"] / (self.limits[1] - self.limits[0])
        )

    def cost(self, candidate: tuple[float, float, float]) -> float:
        """Worst case over the plants of normalised ITAE plus penalties."""
        kp, ki, kd = candidate
        gains = self.gains(kp, ki, kd)
        worst_itae, worst, feasible = 0.0, 0.0, True
        for index, (num_g, den_g) in enumerate(self.polys_g):
            polys = loop_polys(num_g, den_g, kp, ki, kd, gains.derivative_filter)
            if not is_stable(polys["den"]):
                # Rank unstable candidates by how unstable: a slope back to stability.
                return 1e4 + 1e3 * float(np.max(np.roots(polys["den"]).real))
            y, u = unit_step_two_rates(polys, self.T_fast, self.T_slow)
            if not np.all(np.isfinite(y)):
                return 1e4
            gm, pm, _, _ = loop_margins(polys["num_loop"], polys["den_loop"])
            limits = limit_check(self.T, u, self.spec, self.limits)
            settle_from = self.spec.settling_time_s * (1.0 - self.margin)
            overshoot, late = peak_overshoot(y), late_error(self.T, y, settle_from)
            itae = float(np.trapezoid(self.T * np.abs(1.0 - y), self.T))
            # Where the linear control clips, the linear step promises what the actuator cannot
            # give: the real law must meet the step specs too, and its ITAE counts.
            for yd in self.discrete_unit_steps(gains, index, self._signs(limits)):
                if not np.all(np.isfinite(yd)):
                    return 1e4  # max() would pass a NaN figure over as met
                overshoot = max(overshoot, sample_overshoot(yd))
                late = max(late, late_error(self.T_discrete, yd, settle_from))
                itae = max(itae, float(np.trapezoid(self.T_discrete * np.abs(1.0 - yd),
                                                    self.T_discrete)))
            fig = {
                "overshoot": overshoot,
                "late_error": late if math.isfinite(late) else 1.0,
                "pm": pm if math.isfinite(pm) else 180.0,
                "gm": gm if math.isfinite(gm) else 1e3,
                "excess": limits["excess"],
            }
            violation = self.violations(fig, self.margin)
            feasible = feasible and violation == 0.0
            itae_norm = itae / self.spec.settling_time_s**2
            worst_itae = max(worst_itae, itae_norm)
            worst = max(worst, itae_norm + _PENALTY * violation)
        # Keep the best candidate that met every spec: Nelder-Mead's end point is not always it.
        if feasible and (self.best_feasible is None or worst_itae < self.best_feasible[0]):
            self.best_feasible = (worst_itae, (kp, ki, kd))
        return worst

    def report(self, gains: PIDGains, label: str, index: int) -> LoopReport:
        """Figures of the loop on plant ``index``, on the fine grid, with control.step_info."""
        num_g, den_g = self.polys_g[index]
        polys = loop_polys(num_g, den_g, gains.kp, gains.ki, gains.kd, gains.derivative_filter)
        nan = math.nan
        if not is_stable(polys["den"]):
            info = dict.fromkeys(STEP_INFO_KEYS, nan)
            info["Overshoot"] = math.inf
            return LoopReport(label, info, 0.0, -180.0, nan, nan, math.inf, math.inf, math.inf,
                              math.inf, True, dict(info))
        T = time_grid(self.horizon, REPORT_POINTS, self.spec.saturation_free_after_s)
        y, u = unit_step(polys, T)
        gm, pm, wpc, wgc = loop_margins(polys["num_loop"], polys["den_loop"])
        limits = limit_check(T, u, self.spec, self.limits)
        signs = self._signs(limits) or [1.0]
        discrete = [unit_step_info(yd, self.T_discrete)
                    for yd in self.discrete_unit_steps(gains, index, signs)]
        return LoopReport(
            label=label, step_info=unit_step_info(y, T), gain_margin=gm, phase_margin_deg=pm,
            phase_crossover_rad_s=wpc, gain_crossover_rad_s=wgc, peak_control=limits["peak"],
            peak_control_after=limits["peak_after"], limit_excess=limits["excess"],
            itae=float(np.trapezoid(T * np.abs(1.0 - y), T)),
            saturates=bool(limits["saturating"]) or self.rate_limited,
            discrete_step_info=worst_info(discrete),
        )


def refine(
    problem: DesignProblem,
    starts: list[tuple[float, float, float]],
    td_scale: float,
    labels: list[str],
    integrating: bool,
) -> tuple[PIDGains, tuple[LoopReport, ...], tuple[str, ...], PIDGains]:
    """Scans the SIMC starting points, refines the best with Nelder-Mead, reports, checks.
    Returns the gains, the report per plant (``labels``), why the spec is not met (empty when
    it is) and the starting gains.

    ``integrating``: the plants integrate (heading), so a negligible ki is reported as 0.
    """
    spec, limits = problem.spec, problem.limits
    # SIMC's integral time is set for disturbance rejection; with the reference through
    # kp + ki/s (no set-point weight in controllers/pid.py) it overshoots on integrating
    # plants, so the scan also tries slower integrals.
    candidates = [
        (kp, max(ki / m, kp / spec.max_integral_time_s), kd)
        for kp, ki, kd in starts for m in _TI_MULTIPLIERS
    ]
    start = min(candidates, key=problem.cost)

    # x = (ln kp, ln Ti, Td / td_scale): logs keep gains positive and steps relative;
    # Ti = kp / ki, Td = kd / kp in units of td_scale, the natural size of a derivative time.
    kp0, ki0, kd0 = start
    x0 = [math.log(kp0), math.log(kp0 / ki0)]
    steps = [math.log(1.5), math.log(2.0)]
    # Integral times of many horizons act as none: a bound there stops the simplex crawling
    # towards ki = 0 on integrating plants.
    ln_ti_max = min(math.log(_TI_BOUND * problem.horizon),
                    math.log(spec.max_integral_time_s))
    x0[1] = min(x0[1], ln_ti_max)
    lower, upper = [x0[0] - 12, x0[1] - 12], [x0[0] + 12, ln_ti_max]
    if spec.use_derivative:
        x0.append(min(kd0 / kp0 / td_scale, _TD_MAX))
        steps.append(0.25)
        lower.append(0.0)
        upper.append(_TD_MAX)

    def unpack(x: np.ndarray) -> tuple[float, float, float]:
        kp = math.exp(x[0])
        kd = kp * x[2] * td_scale if spec.use_derivative else 0.0
        return kp, kp / math.exp(x[1]), kd

    def pack(kp: float, ki: float, kd: float) -> np.ndarray:
        ln_ti = math.log(kp / ki) if ki > 0 else upper[1]
        x = [math.log(kp), ln_ti] + ([kd / kp / td_scale] if spec.use_derivative else [])
        return np.clip(x, lower, upper)

    x = np.array(x0)
    for _ in range(_ATTEMPTS):
        # Two rounds: a fresh simplex around the first result un-sticks a collapsed one.
        for max_evals in (150, 50):
            simplex = np.vstack([x] + [x + np.eye(x.size)[i] * steps[i] for i in range(x.size)])
            res = optimize.minimize(
                lambda z: problem.cost(unpack(z)), x, method="Nelder-Mead",
                bounds=optimize.Bounds(lower, upper),
                options={"initial_simplex": np.clip(simplex, lower, upper),
                         "maxfev": max_evals, "xatol": 5e-3, "fatol": 1e-4},
            )
            x = res.x
        feasible = problem.best_feasible
        kp, ki, kd = feasible[1] if feasible is not None else unpack(x)
        if integrating and ki < kp / (_NEGLIGIBLE_TI * problem.horizon):
            ki = 0.0  # an integral this slow does nothing within the step: say so
        gains = problem.gains(kp, ki, kd)
        reports = tuple(problem.report(gains, label, i) for i, label in enumerate(labels))
        failures = spec_failures(reports, spec, limits)
        if not failures or feasible is None:
            break
        # The coarse grid passed what the fine one fails: aim further inside, refine from here.
        problem.margin += _MARGIN_STEP
        problem.best_feasible = None
        x = pack(kp, ki, kd)
    return gains, reports, failures, problem.gains(*start)
