"""What an episode leaves for evaluation: the driven states at the file's time steps and the
lateral tracking figures (CommonRoadEnv.episode_record in env.py gathers them)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class DrivenState:
    """The ego at one of the file's time steps: position of the centre of gravity [m], yaw
    [rad], longitudinal and lateral speed of the centre of mass in the car frame [m/s], yaw
    rate [rad/s], the front wheels' mean steering angle [rad]."""

    time_step: int
    x: float
    y: float
    yaw: float
    speed: float
    lateral_speed: float
    yaw_rate: float
    steer: float




class TrackingFigures:
    """Lateral tracking over an episode's control periods: the offset from the followed
    lane's centre line in lane-following steps (peak and RMS, m), and the distance from the
    planned path (offset less the path's at the same arc length) in every step (peak, m)."""

    def __init__(self) -> None:
        self.peak_follow, self.sq_follow, self.n_follow, self.peak_path = 0.0, 0.0, 0, 0.0

    def add(self, offset: float, path_error: float, follow: bool) -> None:
        if follow:
            self.peak_follow = max(self.peak_follow, abs(offset))
            self.sq_follow += offset * offset
            self.n_follow += 1
        self.peak_path = max(self.peak_path, abs(path_error))

    def record(self) -> dict[str, float | None]:
        rms = math.sqrt(self.sq_follow / self.n_follow) if self.n_follow else None
        return {"peak_offset_follow_m": self.peak_follow if self.n_follow else None,
                "rms_offset_follow_m": rms, "peak_path_error_m": self.peak_path}


