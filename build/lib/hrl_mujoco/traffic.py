"""Scripted traffic: a randomised speed profile per car and car following in its lane."""

from __future__ import annotations

import math
from dataclasses import dataclass

FOLLOW_GAIN = 0.5  # 1/s, speed command per m of gap error (a gentle, stable follower)


@dataclass(frozen=True)
class SpeedProfile:
    """v(t) = cruise + amplitude * sin(2 pi t / period + phase), never below zero [m/s]."""

    cruise: float
    amplitude: float = 0.0
    period: float = 8.0
    phase: float = 0.0

    def __call__(self, t: float) -> float:
        return max(0.0, self.cruise + self.amplitude * math.sin(
            2.0 * math.pi * t / self.period + self.phase))


def follow_speed(own_x: float, own_profile_speed: float, leader_x: float, leader_speed: float,
                 min_gap: float, time_gap: float, car_length: float) -> float:
    """The speed command that keeps the desired bumper gap min_gap + time_gap * v to a leader
    (positions are car centres; ``car_length`` [m] turns their distance into a bumper gap)."""
    gap = leader_x - own_x - car_length
    desired = min_gap + time_gap * leader_speed
    return max(0.0, min(own_profile_speed, leader_speed + FOLLOW_GAIN * (gap - desired)))


def traffic_commands(t: float, xs: list[float], lanes: list[int], profiles: list[SpeedProfile],
                     ego_x: float, ego_lane: int, ego_speed: float, min_gap: float,
                     time_gap: float, car_length: float) -> list[float]:
    """Speed command per car: its profile, slowed to keep its gap to the nearest car ahead in
    its lane (another traffic car, or the ego car once the ego's centre is in that lane)."""
    speeds = [profile(t) for profile in profiles]
    commands = []
    for i, (x, lane) in enumerate(zip(xs, lanes)):
        v = speeds[i]
        if v > 0.0:
            leader_x, leader_v = math.inf, 0.0
            for j, (xj, lane_j) in enumerate(zip(xs, lanes)):
                if j != i and lane_j == lane and x < xj < leader_x:
                    leader_x, leader_v = xj, speeds[j]
            if ego_lane == lane and x < ego_x < leader_x:
                leader_x, leader_v = ego_x, ego_speed
            if leader_x < math.inf:
                v = follow_speed(x, v, leader_x, leader_v, min_gap, time_gap, car_length)
        commands.append(v)
    return commands
