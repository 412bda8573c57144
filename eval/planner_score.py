"""Closed-loop planning score of one episode on a recorded scene, in the manner of nuPlan's
closed-loop score: multipliers (at-fault collisions, drivable area, driving direction, making
progress) times a weighted mean (progress, time to collision, speed limit, comfort), 0-100.

Pure numerical code: the env hands over what it measured (``EgoTrace``, ``CollisionGeometry``,
``RouteProgress``) and every metric is a small named function of them. The functions, their
bounds and weights are documented where they are defined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
    footprints [m]; whether the other stands (a static obstacle, or a vehicle slower than
    STANDING_SPEED), and whether the ego's footprint lay within one lane then."""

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


@dataclass(frozen=True)
class RouteProgress:
    """Arc length [m] along the route from the ego's start to the goal (None without a goal
    position), and how far along it the ego got (clipped to [0, route_length])."""

    route_length: float | None
    driven: float
