"""What an episode leaves for evaluation: ``EpisodeRecord`` (a part of ``CommonRoadEnv``,
env.py) gives the episode's record and its ego trace, with the driven states at the file's time
steps and the lateral tracking figures.

Beyond the endings and comfort figures the record holds what the closed-loop planning score
(eval/planner_score.py) takes: the obstacle and the geometry of the first collision, the route's
length and the ego's progress along it (route.py), whether the ego kept to the drivable area;
``ego_trace`` gives the ego per control period with the lane's heading and speed limit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.reader import heading_error
from hrl_mujoco.envs.commonroad.route import Route, route
from hrl_mujoco.eval.planner_score import (
    CollisionGeometry,
    EgoTrace,
    RouteProgress,
    episode_score,
)
from hrl_mujoco.sim.physics import EgoState

# CommonRoad's obstacle types that are vehicles; any other obstacle a static obstacle of the file
# (a construction zone, a pillar, a building, ...) is an object (CollisionGeometry.other_static).
VEHICLE_KINDS = frozenset({"car", "truck", "bus", "bicycle", "motorcycle", "priorityVehicle",
                           "parkedVehicle", "taxi", "train"})
# The planning score's figures an episode record carries (eval/planner_score.episode_score).
SCORE_FIELDS = ("score", "at_fault", "collision_kind", "progress", "direction_ok", "comfort_ok",
                "no_ego_at_fault_collisions", "drivable_area_compliance",
                "driving_direction_compliance", "ego_is_making_progress",
                "time_to_collision_within_bound", "speed_limit_compliance", "ego_is_comfortable")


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




class EpisodeRecord:
    """The env's record of an episode (a part of CommonRoadEnv: it reads the env's
    ``scenario``, ``physics``, ``trajectory``, ``start_ego``, ``collision``, the episode's
    figures and the lanelet lookup of planning.py)."""

    def episode_record(self) -> dict[str, Any]:
        """The figures of the finished (or current) episode, for evaluation."""
        st = self.start_ego
        ttc = self.min_ttc if math.isfinite(self.min_ttc) else None
        thw = self.min_thw if math.isfinite(self.min_thw) else None
        return {"scenario_id": self.scenario.scenario_id, "termination": self.termination,
                "start_x": st.x, "start_y": st.y, "start_speed": st.speed,
                "min_ttc_s": ttc, "min_thw_s": thw, "time_s": self.physics.time,
                "rms_jerk": math.sqrt(self.jerk_sq / self.jerk_n) if self.jerk_n else 0.0,
                "controller": self.config.control.controller, **self._tracking.record(),
                **self._mpc_record(), **self._score_record()}

    def _mpc_record(self) -> dict[str, Any]:
        """The MPC's solves of the episode: count, failed ones, each one's wall and CPU time
        [ms] (nothing with the PID pair)."""
        t = self._mpc
        if t is None:
            return {}
        return {"mpc_solves": len(t.solve_seconds), "mpc_fallbacks": t.fallbacks,
                "mpc_solve_ms": [1e3 * s for s in t.solve_seconds],
                "mpc_solve_cpu_ms": [1e3 * s for s in t.solve_cpu_seconds]}

    def _score_record(self) -> dict[str, Any]:
        """The record's inputs of the planning score: ``collision_obstacle`` (the file's
        obstacle id) and ``collision_geometry`` (CollisionGeometry as a dict) of the first
        contact, None without one; ``route_length_m`` (None without a goal position) and
        ``route_progress_m`` (RouteProgress); ``drivable_area_ok``: no footprint corner left
        the drivable area (the episode did not end off_road, the first such period ending it);
        and the planning score's figures (SCORE_FIELDS: eval/planner_score.episode_score;
        ``at_fault`` None without a collision)."""
        contact: CollisionGeometry | None = None
        if self.collision is None:
            obstacle, geometry = None, None
        else:
            k, contact = self.collision
            obstacle, geometry = self.scenario.obstacles[k].id, dataclasses.asdict(contact)
        progress = self.route_progress()
        drivable = self.termination != "off_road"
        ttc = self.min_ttc if math.isfinite(self.min_ttc) else None
        score = episode_score(self.ego_trace(), contact, progress, drivable, ttc,
                              goal_reached=self.termination == "goal")
        figures = {key: score[key] for key in SCORE_FIELDS}
        if self.collision is None:
            figures["at_fault"] = None  # a collision's fault: none without one
        return {"collision_obstacle": obstacle, "collision_geometry": geometry,
                "route_length_m": progress.route_length, "route_progress_m": progress.driven,
                "drivable_area_ok": drivable, **figures}

    def route(self) -> Route:
        """The route from the start lanelet to the goal (route.py), built once per episode."""
        found = self.__dict__.get("_route")
        if found is None or found[0] is not self.start_ego:
            st = self.start_ego
            found = self._route = (st, route(self.scenario.network,
                                             self.lanelet_at(st.x, st.y, st.yaw), st.x, st.y,
                                             self.scenario.goal_areas,
                                             self.scenario.goal_centre))
        return found[1]

    def route_progress(self) -> RouteProgress:
        """The route's length and the farthest the ego's position projected along it."""
        r = self.route()
        xy = np.array([(x, y) for _, x, y, _, _ in self.trajectory])
        return RouteProgress(r.length, r.progress(xy))

    def collision_geometry(self, k: int, ego: EgoState, step_index: int | None = None
                           ) -> CollisionGeometry:
        """Both vehicles at physics step ``step_index`` (default: now): the ego as given and
        obstacle ``k`` at that row of the replay."""
        r, o = self.physics.replay, self.scenario.obstacles[k]
        step = self.physics.step_index if step_index is None else step_index
        row = min(step, r.steps - 1)
        speed = float(self._replay_speeds()[row, k])
        hx, hy = self.physics.ego_half_extents
        corners = self._corners(ego)
        return CollisionGeometry(
            ego.x, ego.y, ego.yaw, ego.speed, 2.0 * hx, 2.0 * hy, float(r.x[row, k]),
            float(r.y[row, k]), float(r.yaw[row, k]), speed, o.length, o.width,
            bool(o.static and o.kind not in VEHICLE_KINDS),
            any(bool(shapely.contains_xy(self._polygon(j), corners[:, 0], corners[:, 1]).all())
                for j in self.scenario.network.lanelets))

    def ego_trace(self) -> EgoTrace:
        """The ego per control period from the start (CommonRoadEnv.trajectory), with the
        heading of the centre line of the lanelet under it (the one whose direction is nearest
        the ego's; NaN on no lanelet) at its projection and that lanelet's speed limit [m/s]
        (NaN where the file gives none)."""
        rows = np.array(self.trajectory, dtype=float).reshape(-1, 5)
        heading = np.full(len(rows), np.nan)
        limit = np.full(len(rows), np.nan)
        net = self.scenario.network
        for i, (_, x, y, yaw, _) in enumerate(rows):
            found = self.lanelet_under(x, y, yaw)
            if found is None:
                continue
            k, line = found
            heading[i] = line.heading(line.project(x, y)[0])
            speed_limit = net.lanelets[k].speed_limit
            if speed_limit is not None:
                limit[i] = speed_limit
        return EgoTrace(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4], heading,
                        limit)

    def lanelet_under(self, x: float, y: float, yaw: float) -> tuple[int, Polyline] | None:
        """The lanelet whose polygon holds (x, y) and whose centre line's heading there is
        nearest ``yaw``, with that centre line; None on no lanelet."""
        point = shapely.Point(x, y)
        best, best_err = None, math.inf
        for k in self.scenario.network.lanelets:
            if not self._polygon(k).contains(point):
                continue
            line = self._line(k, "center")
            err = abs(heading_error(yaw, line.heading(line.project(x, y)[0])))
            if err < best_err:
                best, best_err = (k, line), err
        return best
