"""Closed-loop planning score of one episode on a recorded scene, in the manner of nuPlan's
closed-loop score: multipliers (at-fault collisions, drivable area, driving direction, making
progress) times a weighted mean (progress, time to collision, speed limit, comfort), 0-100.

Pure numerical code: the env hands over what it measured (``EgoTrace``, ``CollisionGeometry``,
``RouteProgress``) and every metric is a small named function of them. The functions, their
bounds and weights are documented where they are defined.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

# Thresholds and weights, each as nuPlan's devkit sets it (the metric named beside it):
STANDING_SPEED = 0.05  # m/s; at or below, a vehicle stands (no_ego_at_fault_collisions)
BEHIND_ANGLE = math.radians(150.0)  # the other is behind: its centre seen from the ego's rear
#   axle more than 150 degrees off the ego's heading (nuPlan's is_agent_behind)
REAR_AXLE_BEHIND_CENTRE = 1.461 / 5.176  # of the length: nuPlan's car (Pacifica) has its rear
#   axle 1.461 m behind the centre of its 5.176 m box; used where the env gives no axle position
AT_FAULT_STATIC_MULTIPLIER = 0.5  # no_ego_at_fault_collisions: one collision with an object
DIRECTION_WINDOW_S = 1.0  # driving_direction_compliance: time_horizon
DIRECTION_COMPLIANT_M = 2.0  # against the lane over the window: up to this, compliant (1)
DIRECTION_VIOLATION_M = 6.0  # up to this, 0.5; beyond, 0
MIN_PROGRESS_RATIO = 0.2  # ego_is_making_progress: min_progress_threshold
PROGRESS_DISTANCE_M = 2.0  # ego_progress_along_expert_route: score_progress_threshold
LEAST_MIN_TTC_S = 0.95  # time_to_collision_within_bound: least_min_ttc
MAX_OVERSPEED = 2.23  # m/s; speed_limit_compliance: max_overspeed_value_threshold
COMFORT_BOUNDS = {  # ego_is_comfortable: (lowest, highest) allowed of each signal
    "lon_acceleration": (-4.05, 2.40),  # m/s^2
    "lat_acceleration": (-4.89, 4.89),  # m/s^2
    "lon_jerk": (-4.13, 4.13),  # m/s^3
    "jerk_magnitude": (-8.37, 8.37),  # m/s^3, of the magnitude of the acceleration
    "yaw_rate": (-0.95, 0.95),  # rad/s
    "yaw_acceleration": (-1.93, 1.93),  # rad/s^2
}
# Savitzky-Golay windows of nuPlan's state extractors, 8, 15 and 5 samples at its 10 Hz, here
# in seconds so that any control period gets the same smoothing (the nearest odd sample count).
ACCELERATION_WINDOW_S = 0.8
JERK_WINDOW_S = 1.5
YAW_WINDOW_S = 0.5
WEIGHTS = {  # the weighted mean of nuPlan's closed-loop score
    "progress": 5.0,  # ego_progress_along_expert_route
    "ttc": 5.0,  # time_to_collision_within_bound
    "speed_limit": 4.0,  # speed_limit_compliance
    "comfort": 2.0,  # ego_is_comfortable
}
# Endings that set_summary counts even when none occurred (any other it counts as it meets it).
ENDINGS = ("goal", "collision", "off_road", "loss_of_control", "timeout")


@dataclass(frozen=True)
class EgoTrace:
    """The ego over an episode, one sample per control period from the start: time [s],
    position of the centre of gravity [m], yaw [rad], longitudinal speed [m/s], and the
    heading [rad] of the lane centre line at the ego's projection (NaN where the ego is on
    no lane)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    lane_heading: np.ndarray
    speed_limit: np.ndarray | None = None  # m/s at each sample (NaN where none is known)


@dataclass(frozen=True)
class CollisionGeometry:
    """Both vehicles at the first contact: centre positions [m], yaws [rad], speeds [m/s] and
    footprints [m]; whether the other is a static object (no vehicle: a construction zone, a
    pillar, a building; a parked vehicle is a vehicle, as nuPlan's agents are), and whether
    the ego's footprint lay within one lane then. Whether a vehicle stands follows from its
    speed (STANDING_SPEED)."""

    ego_x: float
    ego_y: float
    ego_yaw: float
    ego_speed: float
    ego_length: float
    ego_width: float
    other_x: float
    other_y: float
    other_yaw: float
    other_speed: float
    other_length: float
    other_width: float
    other_static: bool
    ego_in_lane: bool
    ego_rear_axle_back: float | None = None  # m from the centre back to the rear axle
    #   (None: REAR_AXLE_BEHIND_CENTRE of the length)


@dataclass(frozen=True)
class RouteProgress:
    """Arc length [m] along the route from the ego's start to the goal (None without a goal
    position), and how far along it the ego got (clipped to [0, route_length])."""

    route_length: float | None
    driven: float


# ---------------------------------------------------------------- collisions


def _box_corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """The four corners (4, 2) of a footprint: front left, front right, rear right, rear left."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2.0, width / 2.0]
    return np.array([x, y]) + local @ np.array([[c, s], [-s, c]])


def _segment_meets_box(a: np.ndarray, b: np.ndarray, corners: np.ndarray) -> bool:
    """Whether the segment a-b touches the convex polygon ``corners`` (separating axes: the
    segment's normal and the polygon's edge normals)."""
    edges = np.roll(corners, -1, axis=0) - corners
    axes = np.vstack([[-(b - a)[1], (b - a)[0]], np.column_stack([-edges[:, 1], edges[:, 0]])])
    for axis in axes:
        if not axis.any():
            continue
        seg, box = np.array([a, b]) @ axis, corners @ axis
        if seg.max() < box.min() or box.max() < seg.min():
            return False
    return True


def collision_kind(c: CollisionGeometry) -> str:
    """nuPlan's collision type (no_ego_at_fault_collisions, _get_collision_type), checked in its
    order: ``ego_standing`` (the ego at or below STANDING_SPEED), ``other_standing`` (a static
    obstacle or a vehicle at or below it), ``rear`` (the other's centre behind the ego's rear
    axle, BEHIND_ANGLE, while the ego drives forward), ``front`` (the ego's leading edge
    touches the other's footprint: its front, or its rear while it reverses; nuPlan does not
    look at the sign of the speed), else ``side``."""
    if abs(c.ego_speed) <= STANDING_SPEED:
        return "ego_standing"
    if c.other_static or abs(c.other_speed) <= STANDING_SPEED:
        return "other_standing"
    heading = np.array([math.cos(c.ego_yaw), math.sin(c.ego_yaw)])
    back = (c.ego_rear_axle_back if c.ego_rear_axle_back is not None
            else REAR_AXLE_BEHIND_CENTRE * c.ego_length)
    to_other = np.array([c.other_x, c.other_y]) - (np.array([c.ego_x, c.ego_y]) - back * heading)
    distance = float(np.hypot(*to_other))
    angle = math.acos(float(np.clip(heading @ to_other / distance, -1.0, 1.0))) if distance else 0.0
    if angle > BEHIND_ANGLE and c.ego_speed > 0.0:
        return "rear"
    ego = _box_corners(c.ego_x, c.ego_y, c.ego_yaw, c.ego_length, c.ego_width)
    other = _box_corners(c.other_x, c.other_y, c.other_yaw, c.other_length, c.other_width)
    leading = (ego[0], ego[1]) if c.ego_speed > 0.0 else (ego[2], ego[3])
    if _segment_meets_box(*leading, other):
        return "front"
    return "side"


def at_fault(c: CollisionGeometry) -> bool:
    """Whether the ego caused the collision, by nuPlan's rule (no_ego_at_fault_collisions,
    classify_at_fault_collisions): at fault when it drives into a standing vehicle or object,
    with its front into a moving one, or into one's side while its footprint is not within one
    lane (changing lanes); not at fault when it stands itself, when it is struck from behind, or
    in a side contact while it keeps within its lane."""
    kind = collision_kind(c)
    if kind in ("other_standing", "front"):
        return True
    return kind == "side" and not c.ego_in_lane


def collision_multiplier(at_fault: bool, other_static: bool) -> float:
    """nuPlan's no_ego_at_fault_collisions multiplier: 0 for an at-fault collision with a
    vehicle (or a cyclist or pedestrian: nuPlan allows none), 0.5 for one with a static object
    (it allows one), 1 when the ego is not at fault or did not collide. In [0, 1]."""
    if not at_fault:
        return 1.0
    return AT_FAULT_STATIC_MULTIPLIER if other_static else 0.0


# ---------------------------------------------------------------- multipliers


def drivable_area_multiplier(drivable_area_ok: bool) -> float:
    """nuPlan's drivable_area_compliance: 1 when the ego stayed on the drivable area, else 0.
    nuPlan tolerates a corner up to 0.3 m outside; here the env's off-road rule decides."""
    return 1.0 if drivable_area_ok else 0.0


def _progress_along_lane(trace: EgoTrace) -> np.ndarray:
    """Per step, the displacement [m] along the lane's direction at its start (0 on no lane)."""
    dx, dy = np.diff(trace.x), np.diff(trace.y)
    heading = np.asarray(trace.lane_heading, dtype=float)[:-1]
    along = dx * np.cos(heading) + dy * np.sin(heading)
    return np.where(np.isfinite(along), along, 0.0)


def max_against_lane(trace: EgoTrace) -> float:
    """The largest distance [m, >= 0] the ego moved against its lane's direction within any
    DIRECTION_WINDOW_S (nuPlan's driving_direction_compliance: progress over a 1 s window)."""
    if len(trace.t) < 2:
        return 0.0
    t = np.asarray(trace.t, dtype=float)
    cumulative = np.concatenate([[0.0], np.cumsum(_progress_along_lane(trace))])
    start = np.searchsorted(t, t - DIRECTION_WINDOW_S - 1e-9)
    return float(max(0.0, -(cumulative - cumulative[start]).min()))


def driving_direction_multiplier(trace: EgoTrace) -> float:
    """nuPlan's driving_direction_compliance: 1 when the ego moved at most
    DIRECTION_COMPLIANT_M (2 m) against its lane within any 1 s, 0.5 up to
    DIRECTION_VIOLATION_M (6 m), 0 beyond."""
    against = max_against_lane(trace)
    if against <= DIRECTION_COMPLIANT_M:
        return 1.0
    return 0.5 if against <= DIRECTION_VIOLATION_M else 0.0


def making_progress_multiplier(progress_ratio: float | None) -> float:
    """nuPlan's ego_is_making_progress: 1 when the progress ratio is at least
    MIN_PROGRESS_RATIO (0.2), else 0; 1 without a ratio (no goal position to progress to)."""
    if progress_ratio is None:
        return 1.0
    return 1.0 if progress_ratio >= MIN_PROGRESS_RATIO else 0.0


# ---------------------------------------------------------------- weighted metrics


def progress_ratio(route: RouteProgress) -> float | None:
    """nuPlan's ego_progress_along_expert_route with the route to the goal in place of the
    expert's: min(1, max(driven, 2 m) / max(route length, 2 m)) (PROGRESS_DISTANCE_M keeps a
    short route or a standing ego from dividing noise), in (0, 1]. None without a goal position:
    the score then leaves progress out of its weighted mean and its multiplier at 1."""
    if route.route_length is None:
        return None
    driven = max(float(route.driven), PROGRESS_DISTANCE_M)
    return min(1.0, driven / max(float(route.route_length), PROGRESS_DISTANCE_M))


def ttc_score(min_ttc_s: float | None) -> float:
    """nuPlan's time_to_collision_within_bound: 1 when the least time to collision over the
    episode is at least LEAST_MIN_TTC_S (0.95 s), else 0; 1 when none was measured (None or NaN:
    no vehicle ever closed in)."""
    if min_ttc_s is None or math.isnan(min_ttc_s):
        return 1.0
    return 1.0 if min_ttc_s >= LEAST_MIN_TTC_S else 0.0


def speed_limit_score(trace: EgoTrace) -> float:
    """nuPlan's speed_limit_compliance: 1 - (time integral of the speed above the limit) /
    (MAX_OVERSPEED x the episode's duration), clipped at 0; in [0, 1]. Samples without a known
    limit (NaN, or no limits at all) count as compliant, so 1 where no limit is known."""
    if trace.speed_limit is None or len(trace.t) < 2:
        return 1.0
    t = np.asarray(trace.t, dtype=float)
    duration = float(t[-1] - t[0])
    over = np.asarray(trace.speed, dtype=float) - np.asarray(trace.speed_limit, dtype=float)
    over = np.where(np.isfinite(over), np.maximum(over, 0.0), 0.0)
    if duration <= 0.0:
        return 1.0
    integral = float(np.sum(over[:-1] * np.diff(t)))
    return max(0.0, 1.0 - integral / (MAX_OVERSPEED * duration))


def _odd_window(window_s: float, dt: float, n: int) -> int:
    """The nearest odd sample count to ``window_s`` at period ``dt``, at least 3, at most n."""
    count = max(3, 2 * round((window_s / dt - 1.0) / 2.0) + 1)
    return count if count <= n else (n if n % 2 else n - 1)


def savgol_derivative(y: np.ndarray, dt: float, window: int, order: int = 2,
                      deriv: int = 1) -> np.ndarray:
    """The ``deriv``-th derivative of ``y`` (samples every ``dt`` s) by a Savitzky-Golay
    filter: a polynomial of ``order`` fitted by least squares to each ``window`` samples (odd),
    centred on the sample, and to the first and last window at the ends (scipy's savgol_filter
    with mode "interp", which nuPlan's approximate_derivatives uses), in numpy alone."""
    y = np.asarray(y, dtype=float)
    n = len(y)
    if n < 3 or window < 3:
        return np.zeros(n)
    order = min(order, window - 1)
    offsets = np.arange(window) * dt
    fit = np.linalg.pinv(np.vander(offsets, order + 1, increasing=True))  # values -> coeffs
    windows = np.lib.stride_tricks.sliding_window_view(y, window)
    coeffs = windows @ fit.T  # (n - window + 1, order + 1), c_k of s^k, s from window start
    first = np.clip(np.arange(n) - window // 2, 0, n - window)
    s = (np.arange(n) - first) * dt
    out = np.zeros(n)
    for k in range(deriv, order + 1):
        out += coeffs[first, k] * math.factorial(k) / math.factorial(k - deriv) * s ** (k - deriv)
    return out


def comfort_signals(trace: EgoTrace) -> dict[str, np.ndarray]:
    """The six signals of nuPlan's ego_is_comfortable, from the samples. nuPlan reads the
    accelerations from the ego's state and smooths them (a window of 8 samples); here the
    longitudinal acceleration is the Savitzky-Golay derivative of the speed (window
    ACCELERATION_WINDOW_S), the lateral one is speed x yaw rate (the trace has no lateral
    acceleration sample), the jerks derivatives of the longitudinal acceleration and of the
    acceleration's magnitude (JERK_WINDOW_S), yaw rate and yaw acceleration the first and second
    derivatives of the unwrapped yaw (YAW_WINDOW_S; order 3 for the second, as nuPlan)."""
    t = np.asarray(trace.t, dtype=float)
    n = len(t)
    if n < 3:
        return {name: np.zeros(n) for name in COMFORT_BOUNDS}
    dt = float(np.mean(np.diff(t)))
    speed = np.asarray(trace.speed, dtype=float)
    yaw = np.unwrap(np.asarray(trace.yaw, dtype=float))
    accel_window = _odd_window(ACCELERATION_WINDOW_S, dt, n)
    jerk_window = _odd_window(JERK_WINDOW_S, dt, n)
    yaw_window = _odd_window(YAW_WINDOW_S, dt, n)
    lon = savgol_derivative(speed, dt, accel_window)
    yaw_rate = savgol_derivative(yaw, dt, yaw_window)
    lat = speed * yaw_rate
    return {
        "lon_acceleration": lon,
        "lat_acceleration": lat,
        "lon_jerk": savgol_derivative(lon, dt, jerk_window),
        "jerk_magnitude": savgol_derivative(np.hypot(lon, lat), dt, jerk_window),
        "yaw_rate": yaw_rate,
        "yaw_acceleration": savgol_derivative(yaw, dt, yaw_window, order=3, deriv=2),
    }


def comfort_ok(trace: EgoTrace) -> bool:
    """nuPlan's ego_is_comfortable: every sample of each of the six signals (comfort_signals)
    within its COMFORT_BOUNDS."""
    signals = comfort_signals(trace)
    return all(bool(np.all((signals[name] >= low) & (signals[name] <= high)))
               for name, (low, high) in COMFORT_BOUNDS.items())


# ---------------------------------------------------------------- the score


def episode_score(trace: EgoTrace, collision: CollisionGeometry | None,
                  route: RouteProgress, drivable_area_ok: bool, min_ttc_s: float | None,
                  goal_reached: bool = False) -> dict:
    """nuPlan's closed-loop score of one episode, 0-100: the product of the multipliers (at-fault
    collision, drivable area, driving direction, making progress) times the weighted mean of
    progress (5), time to collision (5), speed limit (4) and comfort (2), times 100. An episode
    that reached its goal counts full progress (it ends there, unlike nuPlan's fixed-length
    runs). Without a goal position progress leaves the mean (its weight with it)."""
    fault = collision is not None and at_fault(collision)
    kind = collision_kind(collision) if collision is not None else None
    multipliers = {
        "no_ego_at_fault_collisions": collision_multiplier(
            fault, collision is not None and collision.other_static),
        "drivable_area_compliance": drivable_area_multiplier(drivable_area_ok),
        "driving_direction_compliance": driving_direction_multiplier(trace),
    }
    progress = 1.0 if goal_reached else progress_ratio(route)
    multipliers["ego_is_making_progress"] = making_progress_multiplier(progress)
    comfortable = comfort_ok(trace)
    weighted = {"ttc": ttc_score(min_ttc_s), "speed_limit": speed_limit_score(trace),
                "comfort": 1.0 if comfortable else 0.0}
    if progress is not None:
        weighted["progress"] = progress
    mean = sum(WEIGHTS[k] * v for k, v in weighted.items()) / sum(WEIGHTS[k] for k in weighted)
    return {
        "score": 100.0 * math.prod(multipliers.values()) * mean,
        **multipliers,
        "ego_progress_along_route": progress,
        "time_to_collision_within_bound": weighted["ttc"],
        "speed_limit_compliance": weighted["speed_limit"],
        "ego_is_comfortable": weighted["comfort"],
        "collision_kind": kind,
        "at_fault": fault,
        "progress": progress,
        "drivable_area_ok": bool(drivable_area_ok),
        "direction_ok": multipliers["driving_direction_compliance"] == 1.0,
        "comfort_ok": comfortable,
        "min_ttc_s": min_ttc_s,
    }


def set_summary(records: Iterable[Mapping], by: str | None = None) -> dict:
    """Over episode records (each an episode_score dict with its ``termination``, and the field
    named ``by``, e.g. a family): the episodes, the mean score, the count of every ending (those
    of ENDINGS always, others as met) and of at-fault collisions. With ``by``, one such summary
    per value of that field under ``groups``, beside the whole set's."""
    records = list(records)

    def summarise(rows: list[Mapping]) -> dict:
        endings = dict.fromkeys(ENDINGS, 0)
        for row in rows:
            endings[row["termination"]] = endings.get(row["termination"], 0) + 1
        scores = [float(row["score"]) for row in rows]
        return {"episodes": len(rows),
                "mean_score": float(np.mean(scores)) if scores else None,
                "endings": endings,
                "at_fault_collisions": sum(bool(row.get("at_fault")) for row in rows)}

    summary = summarise(records)
    if by is not None:
        groups: dict[str, list[Mapping]] = {}
        for row in records:
            groups.setdefault(str(row[by]), []).append(row)
        summary["groups"] = {key: summarise(rows) for key, rows in sorted(groups.items())}
    return summary
