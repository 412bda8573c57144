"""A tracked path in a curved lane's frame, for the MPC (controllers/mpc.py).

``FrenetPath`` is a ``LanePath`` whose x is the arc length s along a lane's centre line and
whose y is the offset d from it (left +), on a centre line of curvature k(s) (piecewise linear
between knots; left turns +). The car's pose enters in the same frame: (s, d, yaw less the
centre line's heading).

The MPC's lateral model is the kinematic bicycle's error dynamics about a reference curve of
curvature kappa (controllers/mpc.py); here the reference is the curve P(s) = C(s) + d_r(s) N(s)
with C the centre line, N its left normal and d_r the LanePath's offset. With a = 1 - k d_r
and b = d_r' (derivatives in s):

    dP/ds = a T + b N                      |dP/ds| = sqrt(a^2 + b^2)
    heading to the centre line's tangent   atan(b / a)
    kappa = (k (a^2 + b^2) + a b'' - b a') / (a^2 + b^2)^(3/2),   a' = -(k' d_r + k b)

``steer_bias`` [rad] is the front-wheel angle the car needs beyond the kinematic bicycle's
to follow a curve (the tyres' slip: understeer is a bias of the curve's sign), set by the
caller from what it measures; the MPC adds it to the path's own steering atan(L kappa).

``lateral_accel_max`` [m/s^2], where set, bounds the MPC's steering at each stage to the
path's own steering plus or minus the kinematic bicycle's steer for that lateral acceleration
at the stage's speed (controllers/mpc.py, TrackingMPC._steer_band).

``horizon`` samples that geometry at the points the car reaches over the MPC's stages, as the
MPC does for a LanePath on the straight road (the distances covered turned into steps of s by
|dP/ds|). The formulas are written so that k = 0 gives the LanePath's numbers to the bit:
a = 1 exactly, and each correction is a factor of exactly 1 or a term of exactly 0.
"""

from __future__ import annotations

import math

import numpy as np

from .tracking import LanePath


class FrenetPath:
    """``offset`` (a LanePath in (s, d)) on a centre line of curvature ``knots_kappa`` [1/m]
    at the arc lengths ``knots_s`` [m] (increasing), linear between them and constant beyond."""

    def __init__(self, offset: LanePath, knots_s: np.ndarray, knots_kappa: np.ndarray):
        s = np.asarray(knots_s, dtype=float)
        k = np.asarray(knots_kappa, dtype=float)
        if s.ndim != 1 or s.shape != k.shape or len(s) < 1 or np.any(np.diff(s) <= 0.0):
            raise ValueError("FrenetPath needs increasing knots_s and as many knots_kappa")
        self.offset = offset
        self.steer_bias = 0.0  # rad, see the module's docstring
        self.lateral_accel_max: float | None = None  # m/s^2, see the module's docstring
        self.knots_s, self.knots_kappa = s, k
        # dk/ds on each knot interval (0 outside the knots).
        self._kappa_slope = (np.diff(k) / np.diff(s)) if len(s) > 1 else np.zeros(0)

    # --- the lane's curvature ----------------------------------------------------------------
    def lane_curvature(self, s: np.ndarray) -> np.ndarray:
        """k(s) [1/m] of the centre line."""
        return np.interp(s, self.knots_s, self.knots_kappa)

    def lane_curvature_slope(self, s: np.ndarray) -> np.ndarray:
        """dk/ds [1/m^2] of the centre line (0 beyond the knots)."""
        s = np.asarray(s, dtype=float)
        if len(self._kappa_slope) == 0:
            return np.zeros_like(s)
        i = np.searchsorted(self.knots_s, s, side="right") - 1
        inside = (i >= 0) & (i < len(self._kappa_slope))
        return np.where(inside, self._kappa_slope[np.clip(i, 0, len(self._kappa_slope) - 1)], 0.0)

    # --- what the tracker's fallback reads (the LanePath's own, in (s, d)) -------------------
    def y_at(self, x: float) -> float:
        return self.offset.y_at(x)

    def slope_at(self, x: float) -> float:
        return self.offset.slope_at(x)

    def project(self, x: float, y: float) -> tuple[float, float]:
        """(s of the nearest reference point, signed distance [m] of the pose (s = ``x``,
        d = ``y``) from the reference curve, left +): the LanePath's projection in (s, d),
        its distance scaled from the flat (s, d) plane to the lane's curved one,
        a sqrt(1 + b^2) / sqrt(a^2 + b^2)."""
        x_on, e = self.offset.project(x, y)
        b = self.offset.slope_at(x_on)
        a = 1.0 - float(self.lane_curvature(x_on)) * self.offset.y_at(x_on)
        return x_on, e * (a * math.sqrt(1.0 + b * b) / math.sqrt(a * a + b * b))

    def horizon(self, x: float, y: float, distances: np.ndarray
                ) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """From the pose (s = ``x``, d = ``y``) and the distances [m] covered in each stage
        (n): (s on the reference, the distance from it [m], then at the n + 1 points reached:
        s [m], d_r [m], the reference's heading to the centre line's tangent [rad] and its
        curvature [1/m])."""
        path = self.offset
        x_on, e_y = self.project(x, y)
        steps = np.zeros(len(distances) + 1)
        np.cumsum(distances, out=steps[1:])
        at = x_on + steps[:-1]  # the uncorrected points: ds = dsigma / |dP/ds| there
        slope = path.slopes(at)
        a = 1.0 - self.lane_curvature(at) * path.sample(at)[0]
        np.cumsum(distances / np.sqrt(a * a + slope * slope), out=steps[1:])
        px = x_on + steps
        d_r, _, kappa_offset = path.sample(px)
        b = path.slopes(px)
        k = self.lane_curvature(px)
        a = 1.0 - k * d_r
        a_slope = -(self.lane_curvature_slope(px) * d_r + k * b)
        norm = a * a + b * b
        # a b'' / norm^1.5 from the LanePath's own curvature b'' / (1 + b^2)^1.5.
        kappa = (a * kappa_offset * ((1.0 + b * b) / norm) ** 1.5
                 + (k * norm - b * a_slope) / norm ** 1.5)
        return x_on, e_y, px, d_r, np.arctan(b / a), kappa
