"""Planning a decision's sub-trajectory on the lanelet centre lines, and finding the ego's lanelet.

``LanePlanning`` is a part of ``CommonRoadEnv`` (env.py): ``_plan`` turns an (option, choice)
decision into the waypoint path of one step in a lane's frame (the action's meaning is in
env.py's module docstring); ``lanelet_at`` and ``adjacent`` locate the ego in the network.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from hrl_mujoco.controllers.tracking import LanePath
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.reader import heading_error
from hrl_mujoco.sim.physics import EgoState

FOLLOW_CHOICES = (2.0, 0.0, -2.0)  # m/s added to the speed: faster, keep, slower
FOLLOW_TIME, FOLLOW_MIN = 1.0, 5.0  # s, m: the follow waypoint's distance
CHANGE_CHOICES = ((2.0, 10.0), (2.5, 12.0), (3.0, 14.0))  # (s ahead, at least m): sharp..wide
STEP_SLACK = 1.0  # s past the waypoint's planned time that a step may last
MAX_SPEED = 45.0  # m/s, the highest target speed


@dataclass
class PlannedStep:
    """The sub-trajectory of one step, in the frame of ``lane`` (its centre-line polyline)."""

    lane: Polyline
    lanelet: int
    path: LanePath
    end_s: float
    time_bound: float
    target_speed: float
    # The target speed [m/s] at each control period, called as speed_law(env, ego) (a
    # planner's car-following law); None holds target_speed for the whole step.
    speed_law: Callable[[Any, EgoState], float] | None = None
    label: str | None = None  # the decision as a rendered frame names it (None: the action's)
    # An emergency stop: the speed reference brakes at the config's emergency_jerk and up to
    # its emergency_decel, not at its comfort jerk limit and max_decel.
    emergency: bool = False



class LanePlanning:
    """The env's planning and lanelet lookup (a part of CommonRoadEnv: it reads the env's
    ``scenario``, ``index``, ``lanelet``, ``lane`` and ``tracker``)."""

    def adjacent(self, side: str) -> int | None:
        """The same-direction lanelet beside the ego's on ``side`` ('left' or 'right')."""
        ll = self.scenario.network.lanelets[self.lanelet]
        return ll.left_same if side == "left" else ll.right_same

    def option_lane(self, option: int) -> tuple[int, int, Polyline]:
        """(option, lanelet, its lane polyline) of an option: 1 and 2 the lane to the left and
        right where it is there, else (and for 0) the ego's own lane as option 0."""
        if option in (1, 2):
            side = self.adjacent("left" if option == 1 else "right")
            if side is not None and side in self.scenario.network.lanelets:
                return option, side, self.scenario.network.lane_polyline(side)
        return 0, self.lanelet, self.lane

    def _plan(self, option: int, choice: int, ego: EgoState) -> PlannedStep:
        option, target, lane = self.option_lane(option)
        s, d = lane.project(ego.x, ego.y)
        if option == 0:
            speed = min(max(ego.speed + FOLLOW_CHOICES[choice], 0.0), MAX_SPEED)
            dist = max(FOLLOW_MIN, FOLLOW_TIME * speed)
            end_s = s + dist
            path = LanePath(s, d, s + min(dist, max(FOLLOW_MIN, 2.0 * ego.speed)), 0.0)
            bound = FOLLOW_TIME
        else:
            seconds, least = CHANGE_CHOICES[choice]
            speed = min(max(self.tracker.speed_ref.value, 0.0), MAX_SPEED)
            dist = max(least, seconds * max(ego.speed, 1.0))
            end_s = s + dist
            path = LanePath(s, d, end_s, 0.0)
            bound = seconds + STEP_SLACK
        return PlannedStep(lane, target, path, end_s, bound, speed)

    def plan_step(self, lanelet: int, target_speed: float, duration: float, path: LanePath,
                  speed_law: Callable[[Any, EgoState], float] | None = None,
                  label: str | None = None, emergency: bool = False) -> PlannedStep:
        """A planner's step (CommonRoadEnv.drive): ``path`` in the frame of ``lanelet``'s lane
        (the ego's or one beside it: LaneNetwork.lane_polyline) for ``duration`` seconds, at
        ``target_speed`` or, with ``speed_law``, at that law's target speed; ``label`` names
        the decision in rendered frames; ``emergency``: an emergency stop's braking."""
        lane = (self.lane if lanelet == self.lanelet
                else self.scenario.network.lane_polyline(lanelet))
        speed = min(max(target_speed, 0.0), MAX_SPEED)
        return PlannedStep(lane, lanelet, path, math.inf, duration, speed, speed_law, label,
                           emergency)

    def lanelet_at(self, x: float, y: float, yaw: float, prefer: int | None = None) -> int:
        """The lanelet under (x, y) whose direction is nearest ``yaw``; ``prefer`` where it is
        one of them; else the nearest centre line."""
        net = self.scenario.network
        point = shapely.Point(x, y)
        best, best_err = None, math.inf
        for k in net.lanelets:
            poly = self._polygon(k)
            if not poly.contains(point):
                continue
            line = self._line(k, "center")
            s, _ = line.project(x, y)
            err = abs(heading_error(yaw, line.heading(s)))
            if k == prefer and err < 0.8:
                return k
            if err < best_err:
                best, best_err = k, err
        if best is not None:
            return best
        return min(net.lanelets, key=lambda k: abs(self._line(k, "center").project(x, y)[1]))

    def _line(self, k: int, bound: str) -> Polyline:
        """A new Polyline of lanelet ``k``'s ``bound`` ('center', 'left' or 'right'), copied
        from one built once per scenario."""
        key = (self.index, k, bound)
        line = self._lines.get(key)
        if line is None:
            line = self._lines[key] = Polyline(getattr(self.scenario.network.lanelets[k], bound))
        return copy.copy(line)

    def _polygon(self, k: int) -> shapely.Geometry:
        cache = self.scenario.__dict__.setdefault("_polygons", {})
        if k not in cache:
            ll = self.scenario.network.lanelets[k]
            cache[k] = shapely.Polygon(np.concatenate([ll.left, ll.right[::-1]])).buffer(0.01)
            shapely.prepare(cache[k])
        return cache[k]



def smooth_heading(lane: Polyline, s: float) -> float:
    """The centre line's heading [rad] at ``s``, linear between the segments' midpoints (so
    its rate is the vertex curvature Polyline.kappa), each segment's own beyond the first and
    last midpoints."""
    mid = lane.s[:-1] + 0.5 * lane.seg_len
    i = int(np.searchsorted(mid, s, side="right")) - 1
    if i < 0 or i >= len(mid) - 1:
        return float(lane.heading_seg[min(max(i, 0), len(mid) - 1)])
    w = (s - mid[i]) / (mid[i + 1] - mid[i])
    turn = heading_error(float(lane.heading_seg[i + 1]), float(lane.heading_seg[i]))
    return float(lane.heading_seg[i]) + w * turn

