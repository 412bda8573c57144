"""A planner of PDM-Closed's kind (Dauner et al. 2023) for CommonRoad scenario files
(hrl_mujoco/envs/commonroad/env.py), method ``pdm-planner``.

Every REPLAN_PERIOD a handful of proposals, each a lane (the ego's, at a fork the branch to
the goal, or the one beside it where the route allows), in the ego's lane a lateral offset
(its centre line or LATERAL_OFFSETS to either side) and a target speed (fractions of the
cruise speed, and the speed the goal's time window asks for), is forecast HORIZON seconds on
a kinematic point model along its lane against the recorded vehicles (planner_forecast.py),
with the car-following law of planner_speed.py (IDM towards the target behind the leader,
capped by the bends), and scored with the closed-loop score's terms (eval/planner_score.py):
multipliers for a forecast collision and for leaving the road, times a weighted mean of
progress, time to collision, speed limit, comfort, the route's lane changes and the goal
(arrival inside its time window and its velocity interval, planner_goal.py). The best
proposal is the env's next step (CommonRoadEnv.drive): its lane, tracked by the PID pair (or
the MPC) at the law's speed. docs/planner.md has the terms. It keeps the paper's shape: an
option (which lane) and a choice (which speed) per decision.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import shapely

from hrl_mujoco.agent.planner_forecast import (
    Motion,
    contact_geometry,
    first_contact,
    forecast,
    forecast_times,
)
from hrl_mujoco.agent.planner_goal import (
    GoalTarget,
    arrives_late,
    goal_targets,
    reached_at,
    speed_miss,
    window_miss,
)
from hrl_mujoco.agent.planner_speed import IDM_ACCEL, FollowLaw
from hrl_mujoco.agent.planner_traffic import Traffic, in_lane_frame, recorded_traffic
from hrl_mujoco.controllers.tracking import LanePath
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.planning import (
    CHANGE_CHOICES,
    FOLLOW_MIN,
    MAX_SPEED,
    PlannedStep,
)
from hrl_mujoco.eval.planner_score import (
    COMFORT_BOUNDS,
    LEAST_MIN_TTC_S,
    MAX_OVERSPEED,
    at_fault,
)

METHOD = "pdm-planner"
REPLAN_PERIOD = 0.5  # s, how long a chosen proposal is driven before the next decision
# The target speeds: fractions of the cruise speed (PDM-Closed's five fractions of the speed
# limit; here also 0, stopping, and 1.25: IDM approaches its target slowly, and a goal
# window or a follower may ask for more), fastest first (ties go to the first).
SPEED_FRACTIONS = (1.25, 1.0, 0.75, 0.5, 0.25, 0.0)
CHANGE_TIME, CHANGE_MIN = CHANGE_CHOICES[1]  # s, m: a lane change's length (the env's normal)
FOLLOW_BLEND_TIME = 2.0  # s: lane following returns to the centre over this (at least FOLLOW_MIN)
OPTIONS = ("follow", "change left", "change right")
# Lateral offsets [m] from the ego lane's centre line, each to the left and to the right
# (PDM-Closed's centre-line offsets): a tight junction turn can sweep the body's corners out of
# a narrow lane on its centre line, and a path a little to one side keeps them on the road.
LATERAL_OFFSETS = (0.5,)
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
    "keep_lane": 1.0,  # 1 for the lane of the step being driven: a change must gain more
    "goal_time": 10.0,  # inside the goal's stretch during its time window, or as near to
    #   it as the best proposal gets
    "goal_speed": 4.0,  # the goal's velocity interval reachable on arrival
}
TTC_BOUND_S = 2.0 * LEAST_MIN_TTC_S  # s, twice nuPlan's bound: a forecast is a point model
PROGRESS_DISTANCE_M = 2.0  # below this best progress every proposal's progress counts 1
GOAL_MISS_SCALE = 5.0  # m: a window missed by this much more than the best proposal's: 1/2
GOAL_SPEED_SCALE = 2.0  # m/s: a velocity interval missed by this much scores 1/2
CRUISE_MIN = 10.0  # m/s: the cruise speed is the start speed, at least this
# The forecast's footprint grown by this (along, across) [m] in the contact test: the tracked
# car is not the forecast's point model (the PID pair's lateral error peaks at a few dm in a
# lane change, and its heading then turns the corners out).
CONTACT_MARGIN = (0.5, 0.3)
FLOW_RANGE = 60.0  # m: the same-direction vehicles this near set the traffic's flow speed
# The tracker's speed-reference bounds the planner drives with, where the config leaves them
# at their defaults (1.5 and 3 m/s^2, the lane-change task's comfort bounds): real traffic
# accelerates and brakes harder (planner_config).
# The MPC's hard limits stay 0.5 m/s^2 above them, as its defaults are above the defaults.
# The PID pair's heading loop is scheduled on speed above 4.5 m/s, the fastest speed its
# committed gains were designed at (4.52 m/s: the gains files' operating_speeds_m_s): the
# files are driven at up to 33 m/s, where the unscheduled loop snaps the car to its path:
# DEU_A99-1_1_T-1 starts at 28 m/s 1.6 degrees off its lane's heading, and the unscheduled
# loop turns it at up to 10.9 m/s^2 of lateral acceleration (nuPlan's comfort bound: 4.89).
# An emergency stop's braking builds up at 20 m/s^3 (6 m/s^2 in 0.3 s, an emergency brake's;
# a choice) instead of the comfort jerk limit's 2.5, which takes 2.4 s to reach 6 m/s^2:
# from 17 m/s, 9 m behind a car at 10 m/s (DEU_Gar-1_1_T-1), that is too late.
# It brakes up to 9 m/s^2 (a choice: 0.92 g, below the car's dry-road stop at 1.05 g,
# DESIGN's brake measurements, so the speed loop keeps some pedal to track it; the speed
# stays within 0.4 m/s of the reference): from 17 m/s a stop at 6 m/s^2 takes 26.6 m, at 9
# 19.8 m (with the 20 m/s^3 build-up), and C-DEU_B471-1_3_T-1 leaves 21 m before a standing
# truck.
PLANNER_CONTROL = {"max_accel": 2.5, "max_decel": 6.0,  # m/s^2
                   "mpc_accel_max": 3.0, "mpc_decel_max": 6.5,  # m/s^2
                   "emergency_jerk": 20.0,  # m/s^3
                   "emergency_decel": 9.0,  # m/s^2
                   "heading_gain_speed": 4.5}  # m/s


@dataclass
class Proposal:
    option: int  # 0 the ego's lane, 1 the lane to the left, 2 to the right
    lanelet: int
    target: float  # m/s
    path: LanePath  # the offset from the lane's centre line along it
    motion: Motion
    lane: Polyline
    goals: list[GoalTarget]
    limit: float  # m/s, the speed limit term's (the cruise speed, or what the goal asks)
    score: float = 0.0
    terms: dict | None = None
    contact_time: float = math.inf  # s, the forecast's first contact with a vehicle
    free_accel: float = IDM_ACCEL  # m/s^2, its speed law's free-road acceleration
    emergency: bool = False  # the emergency stop: braking at the config's emergency_jerk
    #     up to its emergency_decel


class PdmPlanner:
    """``pdm_planner`` as a policy object for run_episode (commonroad_study.py): it reads the
    env and gives the env's next step (``plans``); it keeps no state between decisions."""

    plans = True

    def reset(self) -> None:
        pass

    def __call__(self, env) -> PlannedStep:
        return pdm_planner(env)


def pdm_planner(env) -> PlannedStep:
    """The env's next step (CommonRoadEnv.drive) for its current state (a CommonRoadEnv,
    unwrapped or not): the best proposal's lane and speed law."""
    env = getattr(env, "unwrapped", env)
    return step_for(env, best(proposals(env)))


def step_for(env, top: Proposal) -> PlannedStep:
    """The env's next step driving proposal ``top`` (its lane, path and speed law), with the
    env's decision (option, speed change) set for the record."""
    law = FollowLaw(env.lane if top.lanelet == env.lanelet else
                    env.scenario.network.lane_polyline(top.lanelet), top.target,
                    accel_bounds(env.config.control, top.emergency), top.free_accel)
    speed = env.physics.ego().speed
    env.decision = (top.option, 0 if top.target > speed + 0.5 else
                    2 if top.target < speed - 0.5 else 1)
    return env.plan_step(top.lanelet, top.target, REPLAN_PERIOD, top.path, law,
                         emergency=top.emergency)


def accel_bounds(ctl, emergency: bool = False) -> tuple[float, float]:
    """The tracker's (max_accel, max_decel) of the control config ``ctl``; an emergency
    stop's braking bound is its emergency_decel (at least max_decel)."""
    return ctl.max_accel, max(ctl.max_decel, ctl.emergency_decel) if emergency else ctl.max_decel


def best(scored: list[Proposal]) -> Proposal:
    """The highest score's proposal; among equal scores (every proposal in contact, all 0)
    the one whose contact comes latest, then the first."""
    order = {id(p): k for k, p in enumerate(scored)}
    return max(scored, key=lambda p: (p.score, p.contact_time, -order[id(p)]))


def planner_config(config):
    """``config`` with PLANNER_CONTROL's bounds where it has the defaults."""
    from hrl_mujoco.envs.config import ScenarioConfig

    default = ScenarioConfig()
    return config.replace(**{k: v for k, v in PLANNER_CONTROL.items()
                             if config.get(k) == default.get(k)})


def flow_speed(cars, s0: float) -> float:
    """The median speed [m/s] along the lane of the vehicles driving its way within
    FLOW_RANGE of the ego now (0 without any)."""
    if cars.s.shape[1] == 0:
        return 0.0
    near = cars.present[0] & cars.same_direction[0] & (np.abs(cars.s[0] - s0) < FLOW_RANGE)
    return float(np.median(cars.along[0, near])) if near.any() else 0.0


def target_speeds(env, goals: list[GoalTarget], s0: float, flow: float) -> list[float]:
    """The proposals' target speeds [m/s], fastest first: SPEED_FRACTIONS of the cruise speed
    (the start speed, at least CRUISE_MIN, raised to the traffic's flow speed and to what the
    goal's window asks for) and the speed that reaches the goal's stretch in the middle of its
    window."""
    limit = speed_limit(env, goals, s0, flow)
    speeds = {round(f * limit, 3) for f in SPEED_FRACTIONS}
    speeds.update(round(min(_needed_speed(g, s0), MAX_SPEED), 3) for g in goals
                  if _needed_speed(g, s0) > 0.0)
    return sorted(speeds, reverse=True)


def speed_limit(env, goals: list[GoalTarget], s0: float, flow: float) -> float:
    """The cruise speed [m/s]: the start speed, at least CRUISE_MIN, raised to the traffic's
    flow speed and to what the goal's window asks for (at most MAX_SPEED)."""
    cruise = max(env.scenario.start.speed, CRUISE_MIN, flow)
    return min(max([cruise, *(_needed_speed(g, s0) for g in goals)]), MAX_SPEED)


def _needed_speed(g: GoalTarget, s0: float) -> float:
    """The constant speed [m/s] that reaches the start of the goal's stretch in the middle of
    its window from ``s0`` (0 without a position, once inside or past the window)."""
    if g.s_range is None or g.window[1] <= 0.0:
        return 0.0
    middle = 0.5 * (max(g.window[0], 0.0) + g.window[1])
    return max(g.s_range[0] - s0, 0.0) / max(middle, 1e-3)


def proposals(env, speeds_for=None, hurry: bool = True, emergency: bool = True,
              offsets: tuple[float, ...] = LATERAL_OFFSETS) -> list[Proposal]:
    """Every proposal, forecast and scored: the ego's lane first (its centre line, then each
    of ``offsets`` to the left and to the right of it), then left, right; the target speeds
    fastest first. ``speeds_for(env, goals, s0, flow)`` gives a lane's target speeds
    (default ``target_speeds``); ``hurry`` adds, to a lane late for the goal's window,
    its fastest target at the tracker's acceleration bound; ``emergency``, where every
    proposal drives into a vehicle, an emergency stop in the ego's lane."""
    speeds_for = speeds_for or target_speeds
    ego = env.physics.ego()
    net = env.scenario.network
    own, own_lane = own_lanelet(env, ego)
    here = net.lane_changes_to_goal(own)
    times = forecast_times()
    traffic = recorded_traffic(env, ego, times)
    half = env.physics.ego_half_extents
    rear_axle = env.vehicle.b  # the footprint's centre ahead of the rear axle (forecast)
    ctl = env.config.control
    bounds = accel_bounds(ctl)
    speed_ref = float(env.tracker.speed_ref.value)
    accel = float(env.tracker.speed_ref.accel)
    now = env.time_step()
    out = []
    for option in range(3):
        if option == 0:
            k, lane = own, own_lane
        else:
            ll = net.lanelets[own]
            k = ll.left_same if option == 1 else ll.right_same
            if k is None or k not in net.lanelets or net.lane_changes_to_goal(k) > here:
                continue
            lane = net.lane_polyline(k)
        cars = in_lane_frame(traffic, lane, times)
        s0, d0 = lane.project(ego.x, ego.y)
        goals = goal_targets(env, lane, now)
        paths = [_path(env, option, k, s0, d0)]
        if option == 0:
            paths += [_path(env, option, k, s0, d0, side * offset)
                      for offset in offsets for side in (1.0, -1.0) if offset > 0.0]
        speeds = speeds_for(env, goals, s0, flow_speed(cars, s0))
        for path in paths:
            first = len(out)
            for target in speeds:
                motion = forecast(lane, cars, times, s0, d0, speed_ref, target, path, half,
                                  bounds, accel, ctl.max_jerk, rear_axle=rear_axle)
                out.append(Proposal(option, k, target, path, motion, lane, goals, speeds[0]))
            fastest = out[first].motion
            if hurry and bounds[0] > IDM_ACCEL and any(
                    arrives_late(fastest.s, fastest.speed, times, g) for g in goals):
                # Late for the goal's window: the fastest target again, accelerating as hard
                # as the tracker's bound allows.
                motion = forecast(lane, cars, times, s0, d0, speed_ref, speeds[0], path, half,
                                  bounds, accel, ctl.max_jerk, free_accel=bounds[0],
                                  rear_axle=rear_axle)
                out.append(Proposal(option, k, speeds[0], path, motion, lane, goals, speeds[0],
                                    free_accel=bounds[0]))
    _score(env, out, traffic, times, half)
    if (emergency and (ctl.emergency_jerk > ctl.max_jerk or ctl.emergency_decel > ctl.max_decel)
            and all(p.score == 0.0 and p.contact_time < math.inf for p in out)):
        # A stop in the ego's lane whose braking builds up at the emergency jerk limit up to
        # the emergency braking bound: the comfort limit's slow build-up of braking, or its
        # bound, can be what makes the contact.
        lane_first = out[0]  # the ego's lane, its fastest target: its path, goals and limit
        m = lane_first.motion
        motion = forecast(lane_first.lane, in_lane_frame(traffic, lane_first.lane, times),
                          times, float(m.s[0]), float(m.d[0]), speed_ref, 0.0, lane_first.path,
                          half, accel_bounds(ctl, emergency=True), accel, ctl.max_jerk,
                          emergency_jerk=ctl.emergency_jerk,
                          rear_axle=rear_axle)
        out.append(dataclasses.replace(lane_first, target=0.0, motion=motion,
                                       free_accel=IDM_ACCEL, emergency=True))
        _score(env, out, traffic, times, half)  # the others' scores stay as they were
    return out


def own_lanelet(env, ego) -> tuple[int, Polyline]:
    """The lanelet (and its lane) the proposals follow: the env's, or where the ego is on a
    fork's branches (it lies in a sibling lanelet, a successor of a predecessor of the env's,
    with its heading within the env's own tolerance: ``lanelet_at``'s ``prefer``) and a
    sibling leads to the goal with fewer lane changes, that sibling: the env's lanelet is the
    branch nearest the ego's heading, which at a fork need not be the route's."""
    net = env.scenario.network
    here = net.lane_changes_to_goal(env.lanelet)
    siblings = {s for p in net.lanelets[env.lanelet].predecessors if p in net.lanelets
                for s in net.lanelets[p].successors if s in net.lanelets}
    better = sorted((net.lane_changes_to_goal(s), s) for s in siblings
                    if net.lane_changes_to_goal(s) < here)
    for _, k in better:
        if env.lanelet_at(ego.x, ego.y, ego.yaw, prefer=k) == k:
            return k, (env.plan.lane if getattr(env, "plan", None) is not None
                       and env.plan.lanelet == k else net.lane_polyline(k))
    return env.lanelet, env.lane


def _path(env, option: int, lanelet: int, s0: float, d0: float, offset: float = 0.0
          ) -> LanePath:
    """The path of a proposal on ``lanelet``'s lane to the offset ``offset`` from its centre
    line: the one being driven where it goes on (a lane change, a return to the centre or to
    an offset keeps its shape through the decisions), else a new one from the ego's offset,
    over a lane change's length or, in lane following, FOLLOW_BLEND_TIME at the ego's
    speed."""
    plan = getattr(env, "plan", None)
    if (plan is not None and plan.lanelet == lanelet and plan.path.x_end > s0
            and plan.path.x_start <= s0 and plan.lane.lanelet == lanelet
            and abs(plan.path.y_end - offset) < 1e-9):
        return plan.path
    speed = env.physics.ego().speed
    blend = (max(CHANGE_MIN, CHANGE_TIME * max(speed, 1.0)) if option
             else max(FOLLOW_MIN, FOLLOW_BLEND_TIME * speed))
    return LanePath(s0, d0, s0 + blend, offset)


def _score(env, scored: list[Proposal], traffic, times: np.ndarray,
           half: tuple[float, float]) -> None:
    sc = env.scenario
    net = sc.network
    progress = [float(p.motion.s[-1] - p.motion.s[0]) for p in scored]
    best_progress = max(progress)
    changes = [net.lane_changes_to_goal(p.lanelet) for p in scored]
    fewest = min(changes)
    # The lane of the step being driven (mid-change, the target lane): keeping it is free.
    driving = env.plan.lanelet if getattr(env, "plan", None) is not None else env.lanelet
    # A goal state is met when all of its intervals hold: each proposal's misses are those of
    # its best state (the least time miss, then the least speed miss).
    # A goal without states constrains nothing (misses 0).
    misses = [min(((window_miss(p.motion.s, p.motion.speed, times, g),
                    speed_miss(p.motion.s, p.motion.speed, g, IDM_ACCEL)) for g in p.goals),
                  default=(0.0, 0.0))
              for p in scored]
    least_time_miss = min(m[0] for m in misses)
    checks = goal_check_times(env, times)
    for p, made, left, (time_miss, v_miss) in zip(scored, progress, changes, misses,
                                                  strict=True):
        m = p.motion
        terms = {
            "progress": 1.0 if best_progress < PROGRESS_DISTANCE_M
            else max(made, 0.0) / best_progress,
            "ttc": 1.0 if m.min_ttc >= TTC_BOUND_S else 0.0,
            "stop": 1.0 if m.stops_behind else 0.0,
            "speed_limit": max(0.0, 1.0 - max(float(m.speed.max()) - p.limit, 0.0)
                               / MAX_OVERSPEED),
            "comfort": _comfort(p.lane, m),
            "route": 1.0 if left <= fewest else 0.0,
            "keep_lane": 1.0 if p.lanelet == driving else 0.0,
            "goal_time": 1.0 / (1.0 + (time_miss - least_time_miss) / GOAL_MISS_SCALE),
            "goal_speed": 1.0 / (1.0 + v_miss / GOAL_SPEED_SCALE),
        }
        multiplier = 1.0
        m, cut = _until_goal(m, traffic, times, p.goals, checks)
        contact = first_contact(m, cut, (half[0] + CONTACT_MARGIN[0], half[1] + CONTACT_MARGIN[1]))
        p.contact_time = math.inf if contact is None else float(times[contact[0]])
        if contact is not None:
            multiplier *= contact_multiplier(m, cut, contact, times, half)
        if _leaves_road(sc.road, m, half):
            multiplier *= OFF_ROAD_MULTIPLIER
        mean = sum(WEIGHTS[k] * v for k, v in terms.items()) / sum(WEIGHTS.values())
        p.terms = {**terms, "multiplier": multiplier}
        p.score = multiplier * mean


def contact_multiplier(m: Motion, traffic: Traffic, contact: tuple[int, int],
                       times: np.ndarray, half: tuple[float, float]) -> float:
    """The multiplier of a forecast contact (sample, vehicle): STRUCK_MULTIPLIER where the
    score's rule (eval/planner_score.py ``at_fault``, on the forecast's poses there:
    ``contact_geometry``) would not find the ego at fault, the ego standing or struck from
    behind; else AT_FAULT_MULTIPLIER."""
    if at_fault(contact_geometry(m, traffic, contact, times, half)):
        return AT_FAULT_MULTIPLIER
    return STRUCK_MULTIPLIER


def _comfort(lane, m: Motion) -> float:
    """1 when the forecast's lateral acceleration v^2 kappa stays within nuPlan's bound."""
    kappa = np.interp(m.s, lane.s, lane.kappa)
    lateral = float(np.max(np.abs(m.speed ** 2 * kappa)))
    return 1.0 if lateral <= COMFORT_BOUNDS["lat_acceleration"][1] else 0.0


def goal_check_times(env, times: np.ndarray) -> np.ndarray:
    """The times [s from now] within the forecast at which the env tests the goal: the file's
    time steps (endings.py)."""
    dt, now = env.scenario.dt, env.physics.time
    first = math.ceil(now / dt - 1e-6) * dt - now
    return np.arange(first, times[-1] + 1e-9, dt)


def _until_goal(m: Motion, traffic: Traffic, times: np.ndarray, goals: list[GoalTarget],
                checks: np.ndarray) -> tuple[Motion, Traffic]:
    """The forecast and the traffic up to the first sample at or after which it is inside a
    goal state at one of the env's goal tests ``checks`` (all of them where none is
    reached): the episode ends there."""
    reached = [k for g in goals if (k := reached_at(m.s, m.speed, times, g, checks))
               is not None]
    if not reached:
        return m, traffic
    n = min(reached) + 1
    return (dataclasses.replace(m, **{f: getattr(m, f)[:n] for f in MOTION_ARRAYS}),
            Traffic(*(getattr(traffic, f)[:n] for f in ("x", "y", "yaw", "present")),
                    traffic.length, traffic.width))


MOTION_ARRAYS = ("s", "d", "speed", "x", "y", "yaw")


def _leaves_road(road, m: Motion, half: tuple[float, float]) -> bool:
    hx, hy = half
    c, s = np.cos(m.yaw), np.sin(m.yaw)
    xs, ys = [], []
    for fx, fy in ((hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)):
        xs.append(m.x + fx * c - fy * s)
        ys.append(m.y + fx * s + fy * c)
    return not bool(shapely.contains_xy(road, np.concatenate(xs), np.concatenate(ys)).all())


__all__ = ["METHOD", "PdmPlanner", "pdm_planner", "proposals"]
