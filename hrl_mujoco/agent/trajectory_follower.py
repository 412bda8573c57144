"""A recorded trajectory (states at a file's time steps, e.g. another planner's episode)
driven by the env's own tracker: a policy of ``plans = True`` for run_episode
(hrl_mujoco/studies/commonroad_study.py), each decision a PlannedStep along the trajectory.

The trajectory's path is the step's frame (a Polyline through its positions), the offset
target 0 (the car blends back onto the path), and the target speed at every control period is
the trajectory's speed a little ahead (the speed reference's lag) plus a feedback on the
along-path position error against the trajectory's schedule, so the car is where the
trajectory was when it was there. Past the trajectory's last state the car holds that state:
the scheduled position stays the last one and the scheduled speed is 0 (it brakes to rest).
A step never runs past the episode's horizon (the env judges its timeout at a step's end).

``tracking_errors`` measures a driven episode against the trajectory at the shared time steps.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrl_mujoco.controllers.tracking import LanePath, SpeedReference
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.planning import FOLLOW_MIN, MAX_SPEED, PlannedStep
from hrl_mujoco.sim.physics import EgoState

STEP_DURATION = 0.5  # s, one decision's step; the schedule is re-read every control period
# Along-path position error -> speed correction. With the speed reference's first-order
# settling (SETTLE_TIME T = 0.7 s) the error obeys e'' + e'/T + K e/T = 0: critical damping at
# K = 1/(4T) = 0.36 1/s; a little below it, so the car closes a gap without overshooting.
POSITION_GAIN = 0.3  # 1/s
POSITION_DEADBAND = 0.2  # m of along-path error left uncorrected (a car at rest does not creep)
MAX_CORRECTION = 3.0  # m/s, the largest speed correction of the position error
# The trajectory's speed is read this far ahead: the speed reference follows its target with
# this settling time, so a ramp in the trajectory's speed is met on time.
SPEED_PREVIEW = SpeedReference.SETTLE_TIME  # s
# Path points nearer than this to the last kept one are dropped: the records' positions are
# rounded to 1 mm, so points a few mm apart (a slow or standing car) give headings of noise.
POINT_SPACING = 1.0  # m
EXTENSION = 100.0  # m of straight path before the first and after the last state, along their yaw
BLEND_TIME = 1.0  # s at the current speed (at least FOLLOW_MIN m) to blend back onto the path


@dataclass(frozen=True)
class Trajectory:
    """States of a trajectory: time since the episode's start [s], position of the car's
    centre [m], yaw [rad], speed [m/s] (arrays of one length, times increasing)."""

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray

    @classmethod
    def from_states(cls, states: Sequence[Sequence[float]], dt: float,
                    initial_time_step: int = 0) -> Trajectory:
        """From rows ``[time_step, x, y, yaw, speed]`` (a file's time steps of ``dt`` s, the
        episode starting at ``initial_time_step``)."""
        rows = np.asarray(states, dtype=float).reshape(-1, 5)
        if len(rows) == 0:
            raise ValueError("a trajectory needs at least one state")
        time = (rows[:, 0] - initial_time_step) * dt
        if np.any(np.diff(time) <= 0.0):
            raise ValueError("a trajectory's time steps must increase")
        return cls(time, rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4])

    @property
    def end_time(self) -> float:
        return float(self.time[-1])

    def path(self) -> Polyline:
        """The path through the positions (POINT_SPACING apart at least), extended straight by
        EXTENSION before the first state along its yaw and after the last along its."""
        keep = [0]
        for i in range(1, len(self.x)):
            j = keep[-1]
            if math.hypot(self.x[i] - self.x[j], self.y[i] - self.y[j]) >= POINT_SPACING:
                keep.append(i)
        pts = np.stack([self.x[keep], self.y[keep]], axis=1)
        first = pts[0] - EXTENSION * np.array([math.cos(self.yaw[0]), math.sin(self.yaw[0])])
        last = pts[-1] + EXTENSION * np.array([math.cos(self.yaw[-1]), math.sin(self.yaw[-1])])
        return Polyline(np.concatenate([[first], pts, [last]]))

    def arc_lengths(self, path: Polyline) -> np.ndarray:
        """Each state's arc length along ``path`` (projected in order, so a path that passes
        near itself is followed along; never decreasing)."""
        line = copy.copy(path)
        s = np.array([line.project(float(x), float(y))[0] for x, y in zip(self.x, self.y)])
        return np.maximum.accumulate(s)


class TrajectoryFollower:
    """Drives ``trajectory`` with the env's tracker (module docstring): called with the env at
    each decision, it returns the PlannedStep of the next STEP_DURATION seconds."""

    plans = True  # run_episode hands the step to env.drive

    def __init__(self, trajectory: Trajectory, duration: float = STEP_DURATION,
                 position_gain: float = POSITION_GAIN):
        if duration <= 0.0:
            raise ValueError(f"duration must be > 0 s, got {duration}")
        self.trajectory = trajectory
        self.duration = duration
        self.position_gain = position_gain
        self._path = trajectory.path()
        self._s = trajectory.arc_lengths(self._path)
        self.lane = copy.copy(self._path)

    def reset(self) -> None:
        """A new episode: the path's projection starts its search afresh."""
        self.lane = copy.copy(self._path)

    def scheduled(self, t: float) -> tuple[float, float]:
        """(arc length [m], speed [m/s]) the trajectory has at time ``t`` [s]: its last
        position and speed 0 past its end."""
        tr = self.trajectory
        s = float(np.interp(t, tr.time, self._s))
        speed = float(np.interp(t, tr.time, tr.speed)) if t <= tr.end_time else 0.0
        return s, speed

    def target_speed(self, t: float, s: float) -> float:
        """The target speed [m/s] at time ``t`` for a car at arc length ``s``: the scheduled
        speed SPEED_PREVIEW ahead plus the correction of the position error, within
        [0, MAX_SPEED]."""
        s_plan, _ = self.scheduled(t)
        _, speed_ahead = self.scheduled(t + SPEED_PREVIEW)
        error = s_plan - s
        beyond = max(abs(error) - POSITION_DEADBAND, 0.0)
        correction = min(self.position_gain * beyond, MAX_CORRECTION)
        return min(max(speed_ahead + math.copysign(correction, error), 0.0), MAX_SPEED)

    def speed_law(self, env: Any, ego: EgoState) -> float:
        """PlannedStep.speed_law: the target speed for the ego now."""
        s, _ = self.lane.project(ego.x, ego.y)
        return self.target_speed(env.physics.time, s)

    def __call__(self, env: Any) -> PlannedStep:
        ego, now = env.physics.ego(), env.physics.time
        s, d = self.lane.project(ego.x, ego.y)
        blend = max(FOLLOW_MIN, BLEND_TIME * ego.speed)
        # The env judges its timeout at a step's end: a step ends at the episode's horizon,
        # so the car does not drive on past it.
        duration = min(self.duration, max(env.scenario.time_limit - now, 0.0))
        return PlannedStep(self.lane, env.lanelet, LanePath(s, d, s + blend, 0.0), math.inf,
                           duration, self.target_speed(now, s), self.speed_law)


def tracking_errors(trajectory: Trajectory, driven: Sequence[Any], dt: float,
                    initial_time_step: int = 0) -> dict[str, Any]:
    """A driven episode against ``trajectory`` at the time steps both have (``driven``: the
    env's DrivenState per file time step, time steps of ``dt`` s from ``initial_time_step``):
    the largest and RMS lateral distance from the trajectory's path [m] with the time step of
    the largest, the largest along-path error against the schedule [m, + behind] and the
    largest speed error [m/s, driven - planned]; None for each where no step is shared."""
    path = trajectory.path()
    s_plan = trajectory.arc_lengths(path)
    index = {round(float(t) / dt) + initial_time_step: i for i, t in enumerate(trajectory.time)}
    line = copy.copy(path)
    lateral, along, speed, steps = [], [], [], []
    for state in driven:
        i = index.get(int(state.time_step))
        if i is None:
            continue
        s, d = line.project(state.x, state.y)
        lateral.append(d)
        along.append(s_plan[i] - s)
        speed.append(state.speed - trajectory.speed[i])
        steps.append(int(state.time_step))
    if not steps:
        return {"shared_steps": 0, "max_lateral_m": None, "rms_lateral_m": None,
                "max_lateral_step": None, "max_along_m": None, "max_speed_error": None}
    lat = np.abs(lateral)
    k = int(np.argmax(lat))
    return {"shared_steps": len(steps), "max_lateral_m": float(lat[k]),
            "rms_lateral_m": float(np.sqrt(np.mean(lat ** 2))), "max_lateral_step": steps[k],
            "max_along_m": float(along[int(np.argmax(np.abs(along)))]),
            "max_speed_error": float(speed[int(np.argmax(np.abs(speed)))])}
