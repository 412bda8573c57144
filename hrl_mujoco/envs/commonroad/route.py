"""The route from the ego's start lanelet to the goal's lanelets along the lane graph, as one
centre line, for the record's route length and progress (eval.planner_score.RouteProgress).

The route follows LaneNetwork's costs to the goal (lanes.py: metres driven, LANE_CHANGE_COST
per lane change): from each lanelet the move that the cost says is on the cheapest way, a
successor (its centre line appended) or a same-direction neighbour (a lane change: the
neighbour's centre line takes the place of the lanelet's, the arc length continuing along it).
The route's length runs from the start's projection to where the route enters the goal area. commonroad-route-planner is not used: the lane graph here is the one the env and
the rule drive by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.lanes import LaneNetwork, Polyline

GOAL_SAMPLING = 0.5  # m: the route's centre line is tested for the goal area at this spacing


@dataclass(frozen=True)
class Route:
    """The route's centre line, the start's arc length on it and the goal's (None without a
    goal position), in m."""

    line: Polyline
    start_s: float
    goal_s: float | None

    @property
    def length(self) -> float | None:
        return None if self.goal_s is None else max(self.goal_s - self.start_s, 0.0)

    def progress(self, xy: np.ndarray) -> float:
        """How far along the route the farthest of the points (N x 2) projects, from the
        start, within [0, length] (within [0, the line's end] without a goal)."""
        if len(xy) == 0:
            return 0.0
        s, _ = self.line.project_many(np.asarray(xy, dtype=float))
        end = self.goal_s if self.goal_s is not None else self.line.length
        return float(min(max(float(np.max(s)) - self.start_s, 0.0),
                         max(end - self.start_s, 0.0)))


def lanelet_chain(network: LaneNetwork, start: int) -> list[int]:
    """The lanelets of the route from ``start``: each the cheapest move towards the goal until a
    goal lanelet (or, without goal lanelets, the network's end along the route successors)."""
    chain, seen = [start], {start}
    cost = network.cost
    while chain[-1] not in network.goal_lanelets:
        k = chain[-1]
        ll = network.lanelets[k]
        moves = [(cost.get(s, math.inf) + network.length[k], s) for s in ll.successors
                 if s in network.lanelets]
        moves += [(cost.get(a, math.inf) + network.LANE_CHANGE_COST, a)
                  for a in (ll.left_same, ll.right_same) if a is not None and a in network.lanelets]
        if not network.goal_lanelets:
            nxt = network.next_lanelet(k)
            moves = [] if nxt is None else [(0.0, nxt)]
        moves = [m for m in moves if m[1] not in seen and math.isfinite(m[0])]
        if not moves:
            break
        nxt = min(moves)[1]
        chain.append(nxt)
        seen.add(nxt)
    return chain


def route(network: LaneNetwork, start: int, x: float, y: float, goal_areas: list | None,
          goal_centre: tuple[float, float] | None) -> Route:
    """The route from lanelet ``start`` (the ego at x, y) to the goal: it ends where its
    centre line first enters a goal area (``goal_areas``, shapely), else at its last goal
    lanelet's end; the goal centre's projection where the goal states' areas are not all
    known; no end (goal_s None) without a goal position or where the route reaches no goal
    lanelet."""
    parts: list[np.ndarray] = []
    chain = lanelet_chain(network, start)
    for i, k in enumerate(chain):
        ll = network.lanelets[k]
        changed = i > 0 and k in (network.lanelets[chain[i - 1]].left_same,
                                  network.lanelets[chain[i - 1]].right_same)
        if changed:
            parts[-1] = ll.center  # a lane change: the neighbour's centre line instead
        else:
            parts.append(ll.center if not parts else ll.center[1:])
    line = Polyline(np.concatenate(parts))
    start_s, _ = line.project(x, y)
    goal_s = None
    if goal_centre is None:
        pass
    elif goal_areas is None:
        goal_s = min(max(line.project(*goal_centre)[0], start_s), line.length)
    else:
        at = np.append(np.arange(start_s, line.length, GOAL_SAMPLING), line.length)
        xy = np.array([line.point(float(s)) for s in at])
        inside = np.zeros(len(at), dtype=bool)
        for area in goal_areas:
            inside |= shapely.contains_xy(area, xy[:, 0], xy[:, 1])
        if inside.any():
            goal_s = float(at[int(np.argmax(inside))])
        elif chain[-1] in network.goal_lanelets:
            goal_s = line.length
    return Route(line, start_s, goal_s)
