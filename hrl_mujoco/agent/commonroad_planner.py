"""A planner of PDM-Closed's kind (Dauner et al. 2023) for CommonRoad scenario files
(hrl_mujoco/envs/commonroad/env.py), method ``pdm-planner``.

Each decision: every admissible (option, choice) of the env is a proposal; each is forecast
HORIZON seconds on a kinematic point model along its lane against the recorded vehicles
(planner_forecast.py) and scored with the closed-loop score's terms (eval/planner_score.py):
multipliers for a forecast collision and for leaving the road, times a weighted mean of
progress, time to collision, speed limit, comfort, the route's lane changes and the goal
(arrival inside its time window and its velocity interval, planner_goal.py). The best
proposal is driven; ties go to the earlier in PROPOSAL_ORDER. docs/planner.md has the terms.

Proposals: the three lane-following choices always (target speed +2, 0, -2 m/s, the env's
FOLLOW_CHOICES, capped to [0, MAX_SPEED]); a lane change (sharp, normal, wide) where the env
has a same-direction lane on that side and it needs no more lane changes to the goal than
the ego's lanelet (``LaneNetwork.lane_changes_to_goal``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from hrl_mujoco.agent.planner_forecast import (
    ACTION_ACCEL,
    Motion,
    first_contact,
    forecast_times,
    in_lane_frame,
    rear_struck,
    recorded_traffic,
)
from hrl_mujoco.agent.planner_forecast import drive as drive_proposal
from hrl_mujoco.agent.planner_goal import goal_targets, speed_miss, window_miss
from hrl_mujoco.envs.commonroad.planning import CHANGE_CHOICES, FOLLOW_CHOICES, MAX_SPEED
from hrl_mujoco.eval.planner_score import COMFORT_BOUNDS, LEAST_MIN_TTC_S, MAX_OVERSPEED

METHOD = "pdm-planner"
# Ties go to the first: keep the lane at the speed, then faster, slower; then the normal lane
# changes (left first), the sharp ones, the wide ones.
PROPOSAL_ORDER = ((0, 1), (0, 0), (0, 2), (1, 1), (2, 1), (1, 0), (2, 0), (1, 2), (2, 2))
# Multipliers (nuPlan's: an at-fault collision or leaving the drivable area zeroes the score).
AT_FAULT_MULTIPLIER = 0.0  # a forecast contact the ego drives into
STRUCK_MULTIPLIER = 0.3  # a forecast contact from behind: not the ego's fault, still an end
OFF_ROAD_MULTIPLIER = 0.0  # a footprint corner off the road in the forecast
# The weighted mean's terms (progress, ttc and comfort nuPlan's weights; the goal's and the
# route's weigh more, so that reaching the goal decides where it can).
WEIGHTS = {
    "progress": 5.0,  # along the lane, over the best proposal's (nuPlan's ego_progress)
    "ttc": 5.0,  # 1 when the forecast's time to collision stays at least TTC_BOUND_S
    "stop": 5.0,  # 1 when the forecast ends with room to stop behind the leader
    "speed_limit": 4.0,  # overspeed over the cruise speed (no speed limits in the files)
    "comfort": 2.0,  # lateral acceleration of the forecast within nuPlan's bound
    "route": 6.0,  # 1 at the fewest lane changes still needed among the proposals
    "keep_lane": 1.0,  # 1 for lane following: a change must gain more than this to be driven
    "goal_time": 10.0,  # inside the goal's stretch during its time window, or as near to
    #   it as the best proposal gets
    "goal_speed": 4.0,  # the goal's velocity interval reachable on arrival
}
# Twice nuPlan's bound (LEAST_MIN_TTC_S, 0.95 s): the env's actions brake at about 2 m/s^2.
# Measured on the 256 real files (kinematic): the same goals (123), 46 collisions instead of 51.
TTC_BOUND_S = 2.0 * LEAST_MIN_TTC_S
PROGRESS_DISTANCE_M = 2.0  # below this best progress every proposal's progress counts 1
GOAL_MISS_SCALE = 5.0  # m: a window missed by this much more than the best proposal's: 1/2
GOAL_SPEED_SCALE = 2.0  # m/s: a velocity interval missed by this much scores 1/2
CRUISE_MIN = 10.0  # m/s: the cruise speed is the start speed, at least this


@dataclass
class Proposal:
    option: int
    choice: int
    lanelet: int
    motion: Motion
    score: float = 0.0
    terms: dict | None = None
    contact_time: float = math.inf  # s, the forecast's first contact with a vehicle


class PdmPlanner:
    """``pdm_planner`` as a policy object for run_episode (commonroad_study.py): it reads the
    env, not the observation (``reads_env``), and keeps no state between decisions."""

    reads_env = True

    def reset(self) -> None:
        pass

    def __call__(self, env) -> tuple[int, int]:
        return pdm_planner(env)


def pdm_planner(env) -> tuple[int, int]:
    """(option, choice) for the env's current state (a CommonRoadEnv, unwrapped or not)."""
    return best(proposals(getattr(env, "unwrapped", env)))[:2]


def best(scored: list[Proposal]) -> tuple[int, int, Proposal]:
    """The highest score's proposal; among equal scores (every proposal in contact, all 0)
    the one whose contact comes latest, then the earliest in PROPOSAL_ORDER."""
    top = max(scored, key=lambda p: (p.score, p.contact_time,
                                     -PROPOSAL_ORDER.index((p.option, p.choice))))
    return top.option, top.choice, top


def proposals(env) -> list[Proposal]:
    """Every admissible proposal, forecast and scored, in PROPOSAL_ORDER."""
    ego = env.physics.ego()
    net = env.scenario.network
    here = net.lane_changes_to_goal(env.lanelet)
    times = forecast_times()
    traffic = recorded_traffic(env, ego, times)
    half = env.physics.ego_half_extents
    ctl = env.config.control
    bounds = (ctl.max_accel, ctl.max_decel)
    speed_ref = float(env.tracker.speed_ref.value)
    lanes = {}
    out = []
    for option, choice in PROPOSAL_ORDER:
        if option == 0:
            k, lane = env.lanelet, env.lane
        else:
            k = env.adjacent("left" if option == 1 else "right")
            if k is None or k not in net.lanelets or net.lane_changes_to_goal(k) > here:
                continue
            lane = net.lane_polyline(k)
        if k not in lanes:
            lanes[k] = (lane, in_lane_frame(traffic, lane, times))
        lane, cars = lanes[k]
        s0, d0 = lane.project(ego.x, ego.y)
        if option == 0:
            target = min(max(ego.speed + FOLLOW_CHOICES[choice], 0.0), MAX_SPEED)
            committed, length = 1.0, 0.0
        else:
            seconds, least = CHANGE_CHOICES[choice]
            target = min(max(speed_ref, 0.0), MAX_SPEED)
            length = max(least, seconds * max(ego.speed, 1.0))
            committed = seconds
        motion = drive_proposal(lane, cars, times, s0, d0, speed_ref, target, committed,
                                length, half, bounds)
        out.append(Proposal(option, choice, k, motion))
    _score(env, out, traffic, times, half)
    return out


def _score(env, scored: list[Proposal], traffic, times: np.ndarray,
           half: tuple[float, float]) -> None:
    sc = env.scenario
    net = sc.network
    cruise = max(sc.start.speed, CRUISE_MIN)
    progress = [float(p.motion.s[-1] - p.motion.s[0]) for p in scored]
    best_progress = max(progress)
    changes = [net.lane_changes_to_goal(p.lanelet) for p in scored]
    fewest = min(changes)
    now = env.time_step()
    lanes = [env.lane if p.lanelet == env.lanelet else net.lane_polyline(p.lanelet)
             for p in scored]
    goals = [goal_targets(env, lane, now) for lane in lanes]
    # A goal state is met when all of its intervals hold: each proposal's misses are those of
    # its best state (the least time miss, then the least speed miss).
    misses = [min((window_miss(p.motion.s, p.motion.speed, times, g),
                   speed_miss(p.motion.s, p.motion.speed, g, ACTION_ACCEL)) for g in gs)
              for p, gs in zip(scored, goals, strict=True)]
    least_time_miss = min(m[0] for m in misses)
    for p, made, left, lane, gs, (time_miss, v_miss) in zip(
            scored, progress, changes, lanes, goals, misses, strict=True):
        m = p.motion
        # A goal window that asks for more than the cruise speed raises the speed limit.
        needed = max((_needed_speed(m, g) for g in gs), default=0.0)
        limit = max(cruise, needed)
        terms = {
            "progress": 1.0 if best_progress < PROGRESS_DISTANCE_M
            else max(made, 0.0) / best_progress,
            "ttc": 1.0 if m.min_ttc >= TTC_BOUND_S else 0.0,
            "stop": 1.0 if m.stops_behind else 0.0,
            "speed_limit": max(0.0, 1.0 - max(float(m.speed.max()) - limit, 0.0) / MAX_OVERSPEED),
            "comfort": _comfort(lane, m),
            "route": 1.0 if left <= fewest else 0.0,
            "keep_lane": 1.0 if p.option == 0 else 0.0,
            "goal_time": 1.0 / (1.0 + (time_miss - least_time_miss) / GOAL_MISS_SCALE),
            "goal_speed": 1.0 / (1.0 + v_miss / GOAL_SPEED_SCALE),
        }
        multiplier = 1.0
        contact = first_contact(m, traffic, half)
        p.contact_time = math.inf if contact is None else float(times[contact[0]])
        if contact is not None:
            multiplier *= (STRUCK_MULTIPLIER if rear_struck(m, traffic, contact, half[0])
                           else AT_FAULT_MULTIPLIER)
        if _leaves_road(sc.road, m, half):
            multiplier *= OFF_ROAD_MULTIPLIER
        mean = sum(WEIGHTS[k] * v for k, v in terms.items()) / sum(WEIGHTS.values())
        p.terms = {**terms, "multiplier": multiplier}
        p.score = multiplier * mean


def _needed_speed(m: Motion, g) -> float:
    """The constant speed [m/s] that reaches the start of the goal's stretch at its window's
    end from the forecast's start (0 without a position or once inside)."""
    if g.s_range is None or g.window[1] <= 0.0:
        return 0.0
    return max(g.s_range[0] - float(m.s[0]), 0.0) / g.window[1]


def _comfort(lane, m: Motion) -> float:
    """1 when the forecast's lateral acceleration v^2 kappa stays within nuPlan's bound."""
    kappa = np.interp(m.s, lane.s, lane.kappa)
    lateral = float(np.max(np.abs(m.speed ** 2 * kappa)))
    return 1.0 if lateral <= COMFORT_BOUNDS["lat_acceleration"][1] else 0.0


def _leaves_road(road, m: Motion, half: tuple[float, float]) -> bool:
    hx, hy = half
    c, s = np.cos(m.yaw), np.sin(m.yaw)
    xs, ys = [], []
    for fx, fy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        xs.append(m.x + fx * c - fy * s)
        ys.append(m.y + fx * s + fy * c)
    return not bool(shapely.contains_xy(road, np.concatenate(xs), np.concatenate(ys)).all())


__all__ = ["METHOD", "PdmPlanner", "pdm_planner", "proposals"]
