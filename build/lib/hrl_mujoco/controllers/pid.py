"""Discrete PID law used by both control loops.

Pure Python on scalars: it runs once per control period inside the physics loop, where numpy
calls on single numbers cost more than the arithmetic (docs/DESIGN.md 6).

The law, at control period ``dt`` [s], for reference ``r`` and measurement ``y``:

    e      = r - y
    p      = kp * e
    d_raw  = -(y - y_prev) / dt              derivative on the measurement: no kick on a set-point step
    d      = a * d + (1 - a) * d_raw,   a = tf / (tf + dt)   first-order filter, time constant tf
    u_raw  = p + i + kd * d
    u      = clip(u_raw, lo, hi), then |u - u_prev| <= rate * dt when a rate limit is set
    i     += ki * e * dt   only when that does not push a saturated output further out
                           (conditional integration, the anti-windup)
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class PIDGains:
    """Gains and limits of one loop. Units depend on the loop (see controllers/gains.py)."""

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative_filter: float = 0.0  # s, time constant tf of the derivative filter (0: none)
    output_min: float = -1.0
    output_max: float = 1.0
    rate_limit: float = math.inf  # output units per second (inf: none)
    feedforward: float = 0.0  # output added at zero error (for example the throttle that holds speed)


class PID:
    """One PID loop with output limits, anti-windup, derivative on measurement and rate limit."""

    def __init__(self, gains: PIDGains, dt: float):
        if dt <= 0:
            raise ValueError(f"PID control period must be > 0 s, got {dt}")
        self.gains = gains
        self.dt = dt
        self._alpha = gains.derivative_filter / (gains.derivative_filter + dt)
        self.reset()

    def reset(self, output: float = 0.0) -> None:
        self.integral = 0.0
        self._derivative = 0.0
        self._y_prev: float | None = None
        self.output = output

    def __call__(self, reference: float, measurement: float) -> float:
        g, dt = self.gains, self.dt
        error = reference - measurement
        if self._y_prev is None:
            self._y_prev = measurement
        d_raw = -(measurement - self._y_prev) / dt
        self._y_prev = measurement
        self._derivative = self._alpha * self._derivative + (1.0 - self._alpha) * d_raw
        u_raw = g.feedforward + g.kp * error + self.integral + g.kd * self._derivative
        u = u_raw
        if u > g.output_max:
            u = g.output_max
        elif u < g.output_min:
            u = g.output_min
        step = g.rate_limit * dt
        if u > self.output + step:
            u = self.output + step
        elif u < self.output - step:
            u = self.output - step
        # Anti-windup: integrate unless the output is pinned and the error would push it further.
        saturated_high = u_raw >= g.output_max and error > 0
        saturated_low = u_raw <= g.output_min and error < 0
        if not (saturated_high or saturated_low):
            self.integral += g.ki * error * dt
        self.output = u
        return u
