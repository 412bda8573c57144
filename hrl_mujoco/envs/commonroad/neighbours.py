"""The recorded vehicles around the ego: neighbours along a lane and criticality.

``Neighbours`` is a part of ``CommonRoadEnv`` (env.py): the nearest vehicle ahead and behind in
a lane (``neighbours``, from the per-lane rows of traffic.py's ``LaneTraffic``;
``neighbours_reference`` the same from every obstacle projected afresh), the obstacles' states
now, and the time headway and time to collision to the leader.
"""

from __future__ import annotations

import math

import numpy as np

from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.envs.commonroad.replay import ReplayTraffic
from hrl_mujoco.envs.commonroad.traffic import BLOCK_ROWS, LaneTraffic
from hrl_mujoco.sim.physics import EgoState

SEARCH_RANGE = 100.0  # m, vehicles farther along a lane are not observed


class Neighbours:
    """The env's view of the recorded vehicles (a part of CommonRoadEnv: it reads the env's
    ``physics``, ``scenario``, ``index``, ``lane`` and ``config``)."""

    def _criticality(self, ego: EgoState) -> None:
        """Time headway and time to collision to the leader in the ego's lane (the nearest
        vehicle ahead within half a lane of its centre line), at the file's time steps: THW =
        gap / v_ego, TTC = gap / (v_ego - v_leader) while closing; gap bumper to bumper along
        the lane, speeds along it."""
        leader = self.neighbours(ego, self.lane)[0]
        if leader is None:
            return
        gap, _, rel_speed = leader
        if ego.speed > 0.1:
            self.min_thw = min(self.min_thw, max(gap, 0.0) / ego.speed)
        if rel_speed < -1e-6:
            self.min_ttc = min(self.min_ttc, max(gap, 0.0) / -rel_speed)

    def obstacle_states(self) -> tuple[np.ndarray, ...]:
        """x, y [m], yaw [rad] and speed [m/s] of the obstacles present now (their replay),
        and the mask of those present among all."""
        r = self.physics.replay
        k = min(self.physics.step_index, r.steps - 1)
        present = r.present[k]
        speeds = self._replay_speeds()[k]
        return r.x[k][present], r.y[k][present], r.yaw[k][present], speeds[present], present

    def _replay_speeds(self) -> np.ndarray:
        """The obstacles' speeds along their paths at every row (the traffic's)."""
        return self.traffic.speeds()

    def neighbours(self, ego: EgoState, lane: Polyline | None
                   ) -> tuple[tuple[float, float, float] | None, tuple[float, float, float] | None]:
        """(ahead, behind) in ``lane``: (gap [m], offset from the lane centre [m], speed
        relative to the ego's [m/s]) of the nearest vehicle within half a lane width. A lane
        of ``LaneNetwork.lane_polyline`` takes the obstacles' projections kept per lanelet
        and replay row (``LaneTraffic``); the figures are those of ``neighbours_reference``."""
        if lane is None:
            return None, None
        if lane.lanelet is None:
            return self.neighbours_reference(ego, lane)
        r = self.physics.replay
        k = min(self.physics.step_index, r.steps - 1)
        key = (self.index, k, ego.x, ego.y)
        if self._near_key != key:
            near = r.present[k] & (np.hypot(r.x[k] - ego.x, r.y[k] - ego.y)
                                   < SEARCH_RANGE + 10.0)
            self._near_key, self._near = key, (near, bool(near.any()))
        near, any_near = self._near
        if not any_near:
            return None, None
        s_e, _ = lane.project(ego.x, ego.y)
        c = self._lane_traffic().row(lane.lanelet, k)
        if not c.count:
            return None, None
        half_e = self.physics.ego_half_extents[0]
        ahead = behind = None
        best_ahead = best_behind = math.inf
        # The obstacles' order and a strict '<' keep the first of equal distances (argmin's).
        for i, close in zip(c.positions, near[c.index].tolist()):
            if not close:
                continue
            rel = c.s[i] - s_e
            if 0.0 < rel < SEARCH_RANGE:
                if abs(rel) < best_ahead:
                    best_ahead, ahead = abs(rel), (i, rel)
            elif -SEARCH_RANGE < rel <= 0.0 and abs(rel) < best_behind:
                best_behind, behind = abs(rel), (i, rel)
        out = []
        for found in (ahead, behind):
            if found is None:
                out.append(None)
                continue
            i, rel = found
            gap = abs(rel) - half_e - 0.5 * c.length[i]
            out.append((gap, c.d[i], c.along[i] - ego.speed))
        return out[0], out[1]

    def _lane_traffic(self) -> LaneTraffic:
        """The obstacles in the lanes' frames, kept per file for the replay (its rows are the
        same every episode) and per episode for another traffic, which computes one row at
        a time (its rows ahead of the physics are not written yet)."""
        if self.index not in self._lane_traffics:
            cfg = self.config
            stride = max(1, round(cfg.control.control_period / cfg.vehicle.physics_dt))
            block = BLOCK_ROWS if isinstance(self.traffic, ReplayTraffic) else 1
            self._lane_traffics[self.index] = LaneTraffic(self.scenario.network, self.physics.replay,
                                                    self.traffic.speeds, self._lengths(),
                                                    stride, block)
        return self._lane_traffics[self.index]

    def neighbours_reference(self, ego: EgoState, lane: Polyline
                             ) -> tuple[tuple[float, float, float] | None,
                                        tuple[float, float, float] | None]:
        """``neighbours`` from the obstacles' states now, every obstacle projected afresh."""
        x, y, yaw, speed, present = self.obstacle_states()
        lengths = self._lengths()[present]
        near = np.hypot(x - ego.x, y - ego.y) < SEARCH_RANGE + 10.0
        x, y, yaw, speed, lengths = x[near], y[near], yaw[near], speed[near], lengths[near]
        if len(x) == 0:
            return None, None
        s_e, _ = lane.project(ego.x, ego.y)
        s, d = lane.project_many(np.stack([x, y], axis=1))
        inside = np.abs(d) < 1.75
        rel = s - s_e
        half_e = self.physics.ego_half_extents[0]
        gap = np.abs(rel) - half_e - 0.5 * lengths
        lane_heading = lane.headings(s)
        along = speed * np.cos(yaw - lane_heading)
        out = []
        for mask in (inside & (rel > 0) & (rel < SEARCH_RANGE),
                     inside & (rel <= 0) & (rel > -SEARCH_RANGE)):
            if not mask.any():
                out.append(None)
                continue
            j = np.flatnonzero(mask)[np.argmin(np.abs(rel[mask]))]
            out.append((float(gap[j]), float(d[j]), float(along[j] - ego.speed)))
        return out[0], out[1]

    def _lengths(self) -> np.ndarray:
        return np.array([o.length for o in self.scenario.obstacles])
