"""The recorded obstacles' poses at every physics step: the replay the scene's kinematic bodies
follow."""

from __future__ import annotations

import math

import numpy as np

from hrl_mujoco.envs.commonroad.reader import CommonRoadScenario
from hrl_mujoco.sim.road_network import ObstacleReplay


def make_replay(sc: CommonRoadScenario, physics_dt: float, margin: float = 2.0) -> ObstacleReplay:
    """Every obstacle's pose at every physics step from 0 to the time limit plus ``margin`` s."""
    steps = math.ceil((sc.time_limit + margin) / physics_dt) + 2
    at = np.arange(steps) * physics_dt
    n = len(sc.obstacles)
    x, y, yaw = np.zeros((steps, n)), np.zeros((steps, n)), np.zeros((steps, n))
    present = np.zeros((steps, n), dtype=bool)
    from hrl_mujoco.sim.road_network import sample_trajectory

    for j, o in enumerate(sc.obstacles):
        if o.static:
            x[:, j], y[:, j], yaw[:, j], present[:, j] = o.x[0], o.y[0], o.yaw[0], True
            continue
        x[:, j], y[:, j], yaw[:, j], present[:, j] = sample_trajectory(o.times, o.x, o.y, o.yaw, at)
    return ObstacleReplay(x, y, yaw, present)

