"""The recorded obstacles' poses at every physics step (the rows the scene's kinematic bodies
follow) from a traffic object, the env's seam between the scene and its traffic.

The env (env.py) calls, per episode, ``rows = traffic.reset()`` (the ObstacleReplay the physics
reads), then once per control period, before the physics steps, ``traffic.advance(step_index,
nstep, ego)`` (the rows step_index + 1 .. step_index + nstep written from the ego's state at
step_index), and reads the obstacles' speeds along their paths from ``traffic.speeds()``.
Both kinds live in hrl_mujoco/sim/recorded_traffic.py: ``ReplayTraffic`` is the recording
replayed (every row known before the episode: advance does nothing); ``make_traffic`` gives it
or, for the scenario field ``traffic = 'reactive'``, ``ReactiveTraffic`` (its vehicles react to
the ego).
"""

from __future__ import annotations

import math

import numpy as np

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs.commonroad.reader import CommonRoadScenario
from hrl_mujoco.sim.recorded_traffic import (
    EgoFootprint,
    ReactiveTraffic,
    ReplayTraffic,
    recorded_speeds,
    replay_rows,
)
from hrl_mujoco.sim.road_network import ObstacleReplay

REPLAY_MARGIN = 2.0  # s of rows past the episode's last time step


def replay_steps(sc: CommonRoadScenario, physics_dt: float, margin: float = REPLAY_MARGIN) -> int:
    """The rows of a replay: physics steps from 0 to the time limit plus ``margin`` s."""
    return math.ceil((sc.time_limit + margin) / physics_dt) + 2


def make_replay(sc: CommonRoadScenario, physics_dt: float,
                margin: float = REPLAY_MARGIN) -> ObstacleReplay:
    """Every obstacle's pose at every physics step from 0 to the time limit plus ``margin`` s."""
    return replay_rows(sc.obstacles, physics_dt, replay_steps(sc, physics_dt, margin))


def replay_speeds(sc: CommonRoadScenario, physics_dt: float, steps: int) -> np.ndarray:
    """The obstacles' recorded speeds [m/s] interpolated at every physics step."""
    return recorded_speeds(sc.obstacles, physics_dt, steps)


def make_traffic(kind: str, sc: CommonRoadScenario, physics_dt: float):
    """The traffic of the scenario field ``traffic``: 'replay' (ReplayTraffic) or 'reactive'
    (ReactiveTraffic(obstacles, physics_dt, steps) of hrl_mujoco.sim.recorded_traffic, a
    UserError where that module is not installed)."""
    if kind == "replay":
        return ReplayTraffic(sc.obstacles, physics_dt, replay_steps(sc, physics_dt))
    if kind != "reactive":
        raise UserError(f"traffic {kind!r} is not one of replay, reactive")
    return ReactiveTraffic(sc.obstacles, physics_dt, replay_steps(sc, physics_dt))


def traffic_ego(traffic, ego, half_extents: tuple[float, float]):
    """The ego as ``traffic.advance`` takes it: the EgoState for the replay (which reads
    nothing of it), recorded_traffic.EgoFootprint for another traffic."""
    if isinstance(traffic, ReplayTraffic):
        return ego
    return EgoFootprint(ego.x, ego.y, ego.yaw, ego.speed, *half_extents)
