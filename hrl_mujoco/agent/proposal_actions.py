"""The scenario-file agent's actions as the planner's proposals (``train --actions
proposals``): an option picks the lane and a choice the target speed, and the step is that
proposal as the PDM planner (commonroad_planner.py) would drive it.

The env's own actions (``waypoints``, hrl_mujoco/envs/commonroad/planning.py) hold a target
speed for a 1 s step (faster / keep / slower by 2 m/s) with no car following: the agent must
learn to brake for every leader itself. Here each decision lasts the planner's REPLAN_PERIOD
and its speed is the planner's law (planner_speed.py's FollowLaw: IDM behind the lane's leader,
capped by the bends) towards the choice's target:

option   0 the ego's lane, 1 the lane to the left, 2 to the right (the ego's lane where that
         lane is absent)
choice   SPEED_LEVELS x the planner's cruise speed (``speed_limit``: the start speed, at least
         10 m/s, raised to the traffic's flow and to what the goal's window asks for):
         go, ease, stop

The paper's shape stays: an option and a choice per decision, waypoints along a lane tracked
by the PID pair. The warm start's demonstrations come from the planner choosing among these
same nine proposals with its forecast and score (``PlannerDemoPolicy``), so every recorded
action is one the agent can take.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hrl_mujoco.agent.commonroad_planner import (
    REPLAN_PERIOD,
    _path,
    best,
    flow_speed,
    proposals,
    speed_limit,
)
from hrl_mujoco.agent.planner_goal import goal_targets
from hrl_mujoco.agent.planner_speed import FollowLaw
from hrl_mujoco.agent.planner_traffic import in_lane_frame, recorded_traffic
from hrl_mujoco.envs.commonroad.planning import PlannedStep
from hrl_mujoco.envs.commonroad.task import ScenarioTaskEnv

METHOD = "pdm-planner-levels"  # the planner among these proposals alone (LevelsPlanner)
ACTIONS = ("waypoints", "proposals")  # the env's own actions, or these
SPEED_LEVELS = (1.25, 0.75, 0.0)  # x the cruise speed: go, ease, stop (the planner's
#   fastest fraction, a middle one, and its stop)
LANES = ("own lane", "left lane", "right lane")  # the options, as a rendered frame names them
CHOICES = ("go", "ease", "stop")  # the choices (SPEED_LEVELS)
NOW = np.zeros(1)  # s: the traffic's flow speed is read from the vehicles now


def level_speeds(env, goals, s0: float, flow: float) -> list[float]:
    """The three choices' target speeds [m/s] on a lane (``speeds_for`` of the planner's
    ``proposals``): SPEED_LEVELS x its cruise speed, in choice order."""
    limit = speed_limit(env, goals, s0, flow)
    return [level * limit for level in SPEED_LEVELS]


def proposal_step(env, option: int, choice: int) -> PlannedStep:
    """The env's next step (CommonRoadEnv.drive) for the action (option, choice): the lane's
    path (the one being driven where it goes on, as the planner keeps it) at the choice's
    target speed under the planner's speed law, for REPLAN_PERIOD."""
    env = getattr(env, "unwrapped", env)
    ego = env.physics.ego()
    option, k, lane = env.option_lane(int(option))
    s0, d0 = lane.project(ego.x, ego.y)
    goals = goal_targets(env, lane, env.time_step())
    cars = in_lane_frame(recorded_traffic(env, ego, NOW), lane, NOW)
    target = level_speeds(env, goals, s0, flow_speed(cars, s0))[int(choice)]
    ctl = env.config.control
    law = FollowLaw(lane, target, (ctl.max_accel, ctl.max_decel))
    env.decision = (option, int(choice))
    return env.plan_step(k, target, REPLAN_PERIOD, _path(env, option, k, s0, d0), law,
                         f"{LANES[option]} / {CHOICES[int(choice)]} ({target:.1f} m/s)")


def planner_action(env) -> tuple[int, int]:
    """The planner's choice among the nine proposals: every lane it allows (the route's),
    each at the three levels' speeds under the law's own free-road acceleration, on the
    lane's centre line (not the planner's hurried proposal nor its lateral offsets, which no
    action drives), forecast and scored as the planner does; the best as (option, choice)."""
    env = getattr(env, "unwrapped", env)
    scored = proposals(env, speeds_for=level_speeds, hurry=False, emergency=False, offsets=())
    top = best(scored)
    return next(a for p, a in zip(scored, level_actions(scored)) if p is top)


def level_actions(scored: list) -> list[tuple[int, int]]:
    """The action (option, choice) of each of ``proposals(env, speeds_for=level_speeds)``'s
    proposals: its lane and its place among that lane's speeds."""
    seen: dict[int, int] = {}
    actions = []
    for p in scored:
        actions.append((p.option, seen.get(p.option, 0)))
        seen[p.option] = seen.get(p.option, 0) + 1
    return actions


class PlannerDemoPolicy:
    """The warm start's policy in ``env`` (an observation -> action policy that reads the
    env's state instead): ``planner_action``."""

    def __init__(self, env: Any):
        self.env = env

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        return planner_action(self.env)


class LevelsPlanner:
    """``planner_action``'s proposal as a planner for run_episode (commonroad_study.py), the
    method ``pdm-planner-levels``: what the warm start demonstrates, on any env."""

    plans = True

    def reset(self) -> None:
        pass

    def __call__(self, env) -> PlannedStep:
        return proposal_step(env, *planner_action(env))


class ProposalPolicy:
    """A policy of the observation whose actions are proposals (a run trained with
    ``--actions proposals``), as a planner for run_episode (commonroad_study.py): it reads the
    env's observation and gives the env's next step (``plans``). agent/safety_layer.py's
    ``SafeProposalPolicy`` changes ``action``."""

    plans = True

    def __init__(self, policy: Any):
        self.policy = policy
        for name in ("meta", "method", "noise_std", "env_overrides", "obs_size"):
            if hasattr(policy, name):
                setattr(self, name, getattr(policy, name))

    def reset(self) -> None:
        self.policy.reset()

    def __call__(self, env) -> PlannedStep:
        env = getattr(env, "unwrapped", env)
        return proposal_step(env, *self.action(env))

    def action(self, env) -> tuple[int, int]:
        """The (option, choice) to drive now: the policy's, of the env's observation."""
        return self.policy(env.observation())


class ProposalTaskEnv(ScenarioTaskEnv):
    """``ScenarioTaskEnv`` (its rewards, observations and ends) whose action (option, choice)
    is ``proposal_step``'s proposal."""

    def _plan(self, option: int, choice: int, ego) -> PlannedStep:
        return proposal_step(self, option, choice)
