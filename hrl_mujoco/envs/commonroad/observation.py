"""The observation of ``hrl_mujoco/CommonRoad-v0`` (its values are listed in env.py's module
docstring and docs/commonroad.md).

``Observation`` is a part of ``CommonRoadEnv`` (env.py).
"""

from __future__ import annotations

import math

import numpy as np

from hrl_mujoco.envs.commonroad.reader import heading_error
from hrl_mujoco.sim.physics import EgoState

OBS_SIZE = 41
ABSENT_GAP = 100.0  # m


class Observation:
    """The env's observation (a part of CommonRoadEnv: it reads the env's ``scenario``,
    ``lane``, ``lanelet`` and its neighbours and lanes)."""

    def observation(self) -> np.ndarray:
        """The observation of the env's state now (the one its last reset or step gave)."""
        return self._observe(self.physics.ego())

    def _observe(self, ego: EgoState) -> np.ndarray:
        sc, net = self.scenario, self.scenario.network
        lane = self.lane
        s, d = lane.project(ego.x, ego.y)
        obs = np.zeros(OBS_SIZE, dtype=np.float64)
        obs[0], obs[1], obs[2] = ego.speed, self._last_accel, ego.yaw_rate
        obs[3], obs[4] = d, heading_error(ego.yaw, lane.heading(s))
        obs[5:8] = [lane.curvature(s + a) for a in (10.0, 25.0, 50.0)]
        for k, side in ((8, "left"), (9, "right")):
            bound = self._line(net.outermost(self.lanelet, side), side)
            obs[k] = abs(bound.project(ego.x, ego.y)[1])
        if sc.goal_centre is not None:
            gx, gy = sc.goal_centre
            obs[10] = math.hypot(gx - ego.x, gy - ego.y)
            obs[11] = heading_error(math.atan2(gy - ego.y, gx - ego.x), ego.yaw)
            obs[12] = 1.0
        lanes = []
        for j, side in ((13, "left"), (14, "right")):
            k = self.adjacent(side)
            obs[j] = float(k is not None and k in net.lanelets)
        left, right = self.adjacent("left"), self.adjacent("right")
        for k in (left, self.lanelet, right):
            lanes.append(None if k is None or k not in net.lanelets
                         else lane if k == self.lanelet else net.lane_polyline(k))
        i = 15
        for ln in lanes:
            for car in self.neighbours(ego, ln):
                obs[i:i + 4] = (ABSENT_GAP, 0.0, 0.0, 0.0) if car is None else (*car, 1.0)
                i += 4
        obs[39:41] = self.goal_window_left()
        return obs.astype(np.float32)

    def goal_window_left(self) -> tuple[float, float]:
        """Seconds from now to the goal's time window's start and to its end, neither below 0:
        the window is the goal states' earliest start and latest end; a goal without a time
        interval is open from the start to the episode's last time step (its horizon)."""
        sc = self.scenario
        start, end = sc.goal_window or (sc.start.time_step, sc.last_time_step)
        now = self.time_step()
        return max(start - now, 0) * sc.dt, max(end - now, 0) * sc.dt
