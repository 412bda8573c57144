"""The endings of a CommonRoad episode: the events judged each control period and the goal.

``EpisodeEndings`` is a part of ``CommonRoadEnv`` (env.py): ``_events`` judges the state after
a control period (a MuJoCo fault, a collision, leaving the road, a loss of control, the goal at
the file's time steps); ``goal_reached`` is CommonRoad's goal semantics.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from hrl_mujoco.envs.commonroad.records import DrivenState
from hrl_mujoco.envs.task import SIDESLIP_MIN_SPEED, sideslip
from hrl_mujoco.sim.physics import EgoState

MAX_HEIGHT_CHANGE = 0.5  # m


class EpisodeEndings:
    """The env's judgement of each control period (a part of CommonRoadEnv: it reads the env's
    ``physics``, ``scenario``, ``config`` and ``vehicle``)."""

    def _corners(self, ego: EgoState) -> np.ndarray:
        hx, hy = self.physics.ego_half_extents
        c, s = math.cos(ego.yaw), math.sin(ego.yaw)
        local = self._footprint.get((hx, hy))
        if local is None:
            local = self._footprint[(hx, hy)] = np.array([[hx, hy], [hx, -hy], [-hx, hy],
                                                          [-hx, -hy]])
        return np.array([ego.x, ego.y]) + local @ np.array([[c, s], [-s, c]])

    def _events(self, ego: EgoState, t_before: float) -> str | None:
        phys, cfg = self.physics, self.config
        if (phys.time < t_before or not math.isfinite(ego.x + ego.y + ego.speed)
                or abs(phys.ego_height() - self._ride_height) > MAX_HEIGHT_CHANGE
                or phys.diverged()):
            return "physics"
        contact = phys.obstacle_contact_in_step()
        if contact is not None:
            touch = phys.contact_state()  # the first touch, where it came between checks
            self.collision = (contact, self.collision_geometry(contact, ego) if touch is None
                              else self.collision_geometry(contact, *touch))
            return "collision"
        corners = self._corners(ego)
        road = self.scenario.road
        if shapely.contains_xy(road, corners[:, 0], corners[:, 1]).all():
            self.on_road = True
        elif self.on_road or not shapely.contains_xy(road, ego.x, ego.y):
            # Leaving the road: a corner outside once the footprint has been on it; before
            # that (a file's start with a corner over the edge) the centre outside.
            return "off_road"
        # The sideslip bound judges a moving car only, as the lane-change task does: at rest the
        # angle atan2(v_y, v_x) of speeds of a few mm/s is noise (an ego starting at 0 m/s
        # would otherwise end at its first control period).
        bound = cfg.task.loss_of_control_sideslip
        if (bound > 0.0 and math.hypot(ego.speed, ego.lateral_speed) > SIDESLIP_MIN_SPEED
                and abs(sideslip(ego, self.vehicle.b)) > bound):
            return "loss_of_control"
        if self._at_file_step():  # at the file's time steps, as commonroad-crime
            self._criticality(ego)
            if self.goal_reached(ego):
                return "goal"
        return None

    def _at_file_step(self) -> bool:
        steps = self.physics.time / self.scenario.dt
        return abs(steps - round(steps)) < 1e-6

    def _driven_state(self, ego: EgoState) -> DrivenState:
        return DrivenState(self.time_step(), ego.x, ego.y, ego.yaw, ego.speed, ego.lateral_speed,
                           ego.yaw_rate, self.physics.steer_angle())

    def time_step(self) -> int:
        """The file's time step of the current simulated time."""
        sc = self.scenario
        return sc.start.time_step + round(self.physics.time / sc.dt)

    def goal_reached(self, ego: EgoState) -> bool:
        """CommonRoad's goal semantics (GoalRegion.is_reached) on the ego's state now: some
        goal state whose every given interval (time step, position, orientation, velocity)
        holds; a goal with only a time interval is reached at the first time step inside it
        (after the start). Checked at the file's time steps, where CommonRoad's trajectories
        have their states."""
        from commonroad.scenario.state import CustomState

        areas = self.scenario.goal_areas
        step = self.time_step()
        # Cheap necessary conditions first (is_reached copies the state and the goal): some
        # goal state's time and velocity intervals and position hold.
        point = None
        for k, goal_state in enumerate(self.scenario.goal.state_list):
            ts = getattr(goal_state, "time_step", None)
            if ts is not None and not (float(getattr(ts, "start", ts)) <= step
                                       <= float(getattr(ts, "end", ts))):
                continue
            v = getattr(goal_state, "velocity", None)
            if v is not None and hasattr(v, "start") and not (
                    float(v.start) <= ego.speed <= float(v.end)):
                continue
            if areas is not None:
                point = point or shapely.Point(ego.x, ego.y)
                if not areas[k].contains(point):
                    continue
            break
        else:
            return False
        state = CustomState(position=np.array([ego.x, ego.y]), orientation=ego.yaw,
                            velocity=ego.speed, time_step=self.time_step())
        return bool(self.scenario.goal.is_reached(state))

    def _track_comfort(self, ego: EgoState) -> None:
        dt = self.config.control.control_period
        accel = (ego.speed - self._speed_prev) / dt
        if self._accel_prev is not None:
            jerk = (accel - self._accel_prev) / dt
            self.jerk_sq += jerk * jerk
            self.jerk_n += 1
        self._accel_prev, self._speed_prev = accel, ego.speed

