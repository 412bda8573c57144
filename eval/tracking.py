"""Tracking figures from an episode trace: how closely the car followed the path it was given,
and how often its commands and motion left the tracker's limits.

The trace is what the env records with ``record_trace`` on, one row per control period; the
columns used here are the cross-track error (the car's signed distance from the path it
tracks), the lane-change flag (1 while a lane change's blend is under way), the decision and
the commands. Accelerations and jerks are the measured ones (eval/smoothness.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

MIN_SPEED = 0.5  # m/s; slower (starting, waiting) the cross-track error is not counted
COMMAND_TOLERANCE = 1e-6  # rad, rad/s: a command this far past its limit is rounding


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def tracking_figures(cross_track: np.ndarray, lane_change: np.ndarray, choice: np.ndarray,
                     speed: np.ndarray, change_names: Sequence[str]) -> dict[str, float]:
    """RMS of the cross-track error [m] while lane following (``lateral_rms_follow_m``) and
    during lane changes, all of them and per lane-change choice
    (``lateral_rms_change_<name>_m``, ``change_names`` by choice index), and its largest
    magnitude (``lateral_max_m``); only while moving faster than MIN_SPEED and with a path.
    A figure without samples is left out."""
    e = np.asarray(cross_track, dtype=float)
    moving = (np.asarray(speed) > MIN_SPEED) & np.isfinite(e)
    changing = moving & (np.asarray(lane_change) > 0.5)
    groups = {"lateral_rms_follow_m": moving & ~changing, "lateral_rms_change_m": changing}
    for k, name in enumerate(change_names):
        groups[f"lateral_rms_change_{name}_m"] = changing & (np.asarray(choice) == k)
    out = {key: _rms(e[rows]) for key, rows in groups.items() if rows.any()}
    if moving.any():
        out["lateral_max_m"] = float(np.abs(e[moving]).max())
    return out


class Limits(Protocol):
    """The limits whose violations are counted (the MPC's hard constraints, e.g.
    hrl_mujoco.controllers.mpc.MPCLimits)."""

    steer: float  # rad, |steering command|
    steer_rate: float  # rad/s, of the steering command
    accel: float  # m/s^2, measured longitudinal acceleration at most
    decel: float  # m/s^2, ... and at least -decel
    jerk: float  # m/s^3, |measured longitudinal jerk|


def limit_violations(t: np.ndarray, steer: np.ndarray, accel_long: np.ndarray,
                     jerk_long: np.ndarray, limits: Limits) -> dict[str, int]:
    """Control periods past each limit: the steering command and its rate (the commands, as
    sent), the longitudinal acceleration and jerk (as measured on the car); their sum is
    ``violations``."""
    steer = np.asarray(steer, dtype=float)
    rate = np.abs(np.diff(steer)) / np.diff(np.asarray(t, dtype=float))
    a = np.asarray(accel_long, dtype=float)
    out = {"violations_steer": int(np.sum(np.abs(steer) > limits.steer + COMMAND_TOLERANCE)),
           "violations_steer_rate": int(np.sum(rate > limits.steer_rate + COMMAND_TOLERANCE)),
           "violations_accel": int(np.sum((a > limits.accel) | (a < -limits.decel))),
           "violations_jerk": int(np.sum(np.abs(np.asarray(jerk_long)) > limits.jerk))}
    out["violations"] = sum(out.values())
    return out
