"""Waypoint tracking: a smooth path to the target waypoint, a speed reference, two PID loops.

Pure numerical code on scalars (and on arrays where the MPC samples its horizon): the
environment passes the ego's state in and applies the commands it gets back. Units: m, m/s,
rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .gains import ControllerGains
from .pid import PID


def smoothstep5_slope(s: float) -> float:
    """d smoothstep5 / ds."""
    if s <= 0.0 or s >= 1.0:
        return 0.0
    return 30.0 * s * s * (1.0 - s) * (1.0 - s)


def smoothstep5(s: float) -> float:
    """Quintic blend 0 -> 1 with zero slope and curvature at both ends (minimum-jerk shape)."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@dataclass(frozen=True)
class LanePath:
    """y(x): from (x_start, y_start) blend to the lane centre y_end, reached at x_end, then straight.

    A lane-follow path has y_start == y_end. A lane change to a waypoint at (x_end, y_end) is the
    quintic blend, so the lateral acceleration starts and ends at zero.
    """

    x_start: float
    y_start: float
    x_end: float
    y_end: float

    def y_at(self, x: float) -> float:
        span = self.x_end - self.x_start
        if span <= 0.0:
            return self.y_end
        return self.y_start + (self.y_end - self.y_start) * smoothstep5((x - self.x_start) / span)

    def slope_at(self, x: float) -> float:
        """dy/dx of the path at x."""
        span = self.x_end - self.x_start
        if span <= 0.0:
            return 0.0
        return (self.y_end - self.y_start) / span * smoothstep5_slope((x - self.x_start) / span)

    def sample(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y [m], heading [rad], curvature [1/m]) at the points ``xs`` [m], vectorised."""
        span = self.x_end - self.x_start
        if span <= 0.0:
            zero = np.zeros_like(xs)
            return zero + self.y_end, zero, zero
        s, blend, slope = self._blend(xs, span)
        rise = self.y_end - self.y_start
        second = (60.0 * rise / span ** 2) * blend * (1.0 - 2.0 * s)
        y = self.y_start + rise * (s * s * s) * (10.0 + s * (-15.0 + 6.0 * s))
        return y, np.arctan(slope), second / (1.0 + slope * slope) ** 1.5

    def slopes(self, xs: np.ndarray) -> np.ndarray:
        """dy/dx at the points ``xs`` [m], vectorised (``sample``'s slope alone)."""
        span = self.x_end - self.x_start
        if span <= 0.0:
            return np.zeros_like(xs)
        return self._blend(xs, span)[2]

    def _blend(self, xs: np.ndarray, span: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, s (1 - s), dy/dx) at the points ``xs``: s the blend's parameter clipped to
        [0, 1], so that the polynomials are the straight parts outside the blend."""
        s = np.clip((xs - self.x_start) / span, 0.0, 1.0)
        blend = s * (1.0 - s)
        return s, blend, (30.0 * (self.y_end - self.y_start) / span) * blend * blend

    def project(self, x: float, y: float) -> tuple[float, float]:
        """(x of the nearest path point, signed distance of (x, y) from the path [m], left +).

        One Newton step from the point at the same x: exact on straight parts, and within
        millimetres on the lane-change blends (curvature <= 0.2 1/m, offsets < 1 m).
        """
        slope = self.slope_at(x)
        x_on = x + (y - self.y_at(x)) * slope / (1.0 + slope * slope)
        heading = math.atan(self.slope_at(x_on))
        return x_on, (y - self.y_at(x_on)) * math.cos(heading) - (x - x_on) * math.sin(heading)


SNAP_SPEED = 0.005  # m/s; closer than this the reference takes the target exactly


def jerk_limited(wanted: float, accel: float, jerk_step: float, brake_step: float) -> float:
    """The acceleration one step on, towards ``wanted``: changed by at most ``jerk_step``, or
    by at most ``brake_step`` into harder braking."""
    if wanted > accel:
        return min(wanted, accel + jerk_step)
    return max(wanted, accel - brake_step)


class SpeedReference:
    """Speed reference towards the target within the accel/decel limits and a jerk limit.

    The reference's acceleration heads for (target - v) / settle_time, clipped to
    [-max_decel, max_accel], and changes by at most max_jerk per second: an S-curve, so a new
    target speed never asks the car for a step in acceleration. While ``emergency`` is set
    (a planner's emergency stop), braking builds up at ``emergency_jerk`` instead (at least
    max_jerk; None: max_jerk) up to ``emergency_decel`` (at least max_decel; None: max_decel).
    """

    SETTLE_TIME = 0.7  # s, time constant of the final approach to the target speed

    def __init__(self, max_accel: float, max_decel: float, dt: float,
                 max_jerk: float = math.inf, emergency_jerk: float | None = None,
                 emergency_decel: float | None = None):
        self.max_accel = max_accel
        self.max_decel = max_decel
        self.emergency_decel = max(max_decel, emergency_decel or 0.0)
        self.jerk_step = max_jerk * dt
        self.emergency_step = max(max_jerk, emergency_jerk or 0.0) * dt
        self.emergency = False
        self.dt = dt
        self.value = 0.0
        self.accel = 0.0

    def reset(self, speed: float) -> None:
        self.value = speed
        self.accel = 0.0

    def __call__(self, target: float) -> float:
        error = target - self.value
        decel = self.emergency_decel if self.emergency else self.max_decel
        wanted = min(max(error / self.SETTLE_TIME, -decel), self.max_accel)
        a = self.accel
        a = jerk_limited(wanted, a, self.jerk_step,
                         self.emergency_step if self.emergency else self.jerk_step)
        v = self.value + a * self.dt
        if (target - v) * error <= 0.0 or abs(target - v) < SNAP_SPEED:  # reached: settle on it
            v, a = target, 0.0
        self.value, self.accel = max(v, 0.0), a
        return self.value


# Below this speed with a zero target the car is held with full brake (a parked car does not
# creep on the integral of a tiny speed error).
HOLD_SPEED = 0.2  # m/s


PREVIEW_TIME = 0.3  # s; the path heading is read this far ahead, for the steering lag


class SideslipEstimate:
    """The car's sideslip [rad, left +], the angle of its centre of gravity's velocity to its
    heading, low-passed. A heading loop that holds a bend's heading lets the centre of gravity
    drift to the bend's inside (its velocity points inside the heading by this angle) until the
    cross-track term asks for the angle back: about b k times the look-ahead distance at low
    speed (b the rear axle's distance, k the curvature; 0.4-0.7 m in junction turns). The lane
    heading less this estimate holds the velocity, not the heading, along the line. Low-passed
    because the sideslip answers the steering within a control period: unfiltered, it would
    close a loop of gain K_p b / L without a lag."""

    TIME_CONSTANT = 0.1  # s: two control periods; K_p b / L x dt / T stays below 0.6
    MIN_SPEED = 0.5  # m/s: below it the angle of a crawl's velocity is noise; taken as 0

    def __init__(self, dt: float):
        self.blend = min(1.0, dt / self.TIME_CONSTANT)
        self.value = 0.0

    def __call__(self, speed: float, lateral_speed: float) -> float:
        measured = math.atan2(lateral_speed, speed) if speed > self.MIN_SPEED else 0.0
        self.value += self.blend * (measured - self.value)
        return self.value


class WaypointTracker:
    """Longitudinal PID (speed -> pedal) and lateral PID (heading to look-ahead point -> steer).

    Above ``heading_gain_speed`` [m/s] (0: never) the heading loop's error is scaled by
    heading_gain_speed / speed: the car's yaw rate per steering angle grows with its speed
    (v / L), so gains designed at low speeds close a loop that many times faster at highway
    speeds, and a small heading error turns the car at a lateral acceleration past the
    comfort bounds. Scaled, the loop's yaw response time L / (v kp) stays at its value at
    heading_gain_speed (a gain schedule on speed).
    """

    def __init__(self, gains: ControllerGains, dt: float, max_accel: float, max_decel: float,
                 lookahead_time: float, lookahead_min: float, max_jerk: float = math.inf,
                 emergency_jerk: float | None = None, heading_gain_speed: float = 0.0,
                 emergency_decel: float | None = None):
        self.speed_pid = PID(gains.longitudinal, dt)
        self.heading_pid = PID(gains.lateral, dt)
        self.heading_gain_speed = heading_gain_speed
        self.speed_ref = SpeedReference(max_accel, max_decel, dt, max_jerk, emergency_jerk,
                                        emergency_decel)
        self.lookahead_time = lookahead_time
        self.lookahead_min = lookahead_min
        self.path = LanePath(0.0, 0.0, 0.0, 0.0)
        self.target_speed = 0.0

    def reset(self, speed: float, steer: float = 0.0) -> None:
        self.speed_pid.reset()
        self.heading_pid.reset(output=steer)
        self.speed_ref.reset(speed)

    def heading_gain(self, speed: float) -> float:
        """The heading loop's gain factor at ``speed`` (class docstring): 1 up to
        heading_gain_speed, heading_gain_speed / speed above it."""
        limit = self.heading_gain_speed
        return limit / speed if 0.0 < limit < speed else 1.0

    def set_target(self, path: LanePath, target_speed: float) -> None:
        self.path = path
        self.target_speed = target_speed

    def __call__(self, x: float, y: float, yaw: float, speed: float) -> tuple[float, float, float]:
        """(steer [rad], throttle [0..1], brake [0..1]) for one control period."""
        v_ref = self.speed_ref(self.target_speed)
        if v_ref <= 0.0 and speed < HOLD_SPEED:
            self.speed_pid.reset()
            pedal = -1.0
        else:
            pedal = self.speed_pid(v_ref, speed)
        # Heading reference: the path's own heading a little ahead (feedforward, so a lane
        # change starts and ends with zero steering), plus a correction of the cross-track
        # error that closes it over the look-ahead distance.
        lookahead = max(self.lookahead_min, self.lookahead_time * speed)
        path_heading = math.atan(self.path.slope_at(x + PREVIEW_TIME * speed))
        heading_ref = path_heading + math.atan2(self.path.y_at(x) - y, lookahead)
        scale = self.heading_gain(speed)
        steer = self.heading_pid(scale * heading_ref, scale * yaw)
        if pedal >= 0.0:
            return steer, pedal, 0.0
        return steer, 0.0, -pedal
