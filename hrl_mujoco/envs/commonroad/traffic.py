"""The replayed obstacles in a lane's frame, computed in blocks of replay rows and kept.

A recorded obstacle's pose at a replay row is known before the episode, so its projection onto
a lane's centre line (``Polyline.project_many``: arc length s, offset d) and its speed along
the lane do not depend on the ego. ``LaneTraffic`` computes them for every obstacle at a block
of rows at once (one ``project_many`` over rows x obstacles points) and keeps them per
(lanelet, row); ``nearest_in_lane`` then finds the nearest vehicle ahead and behind from the
few obstacles within half a lane of the centre line.

The figures are those of CommonRoadEnv.neighbours_reference: every value is the same
elementwise numpy operation on the same inputs (``project_many`` answers each point alone,
whatever the other points of the call), and the candidates keep the obstacles' order, so the
first of equal distances is the same obstacle
(tests/envs/test_commonroad_traffic.py compares them on recorded episodes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hrl_mujoco.envs.commonroad.lanes import LaneNetwork
from hrl_mujoco.sim.road_network import ObstacleReplay

LANE_HALF_WIDTH = 1.75  # m: a vehicle is in a lane when its centre lies this close to the centre line
BLOCK_ROWS = 20  # rows computed at once (at the env's stride: 1 s at 0.05 s control periods)


@dataclass(frozen=True)
class LaneRow:
    """The obstacles present at one replay row within LANE_HALF_WIDTH of a lane's centre line,
    in the obstacles' order: their indices (an array, for selecting from per-obstacle
    arrays), and as lists of floats the arc length and offset along the lane [m], the speed
    along the lane [m/s] and the footprint length [m]."""

    index: np.ndarray
    s: list[float]
    d: list[float]
    along: list[float]
    length: list[float]

    @property
    def count(self) -> int:
        return len(self.s)

    @property
    def positions(self) -> range:
        return range(len(self.s))


class LaneTraffic:
    """The obstacles of one replay in the frames of a network's lanes
    (``LaneNetwork.lane_polyline``), per (lanelet, replay row)."""

    def __init__(self, network: LaneNetwork, replay: ObstacleReplay,
                 speeds: Callable[[], np.ndarray], lengths: np.ndarray, stride: int,
                 block_rows: int = BLOCK_ROWS):
        """``speeds``: the traffic's table of speeds along the paths (read when rows are
        computed); ``block_rows``: rows computed at once (1 where rows are written during the
        episode, so no row is read before it is written)."""
        self.network = network
        self.replay = replay
        self.speeds = speeds
        self.lengths = lengths
        self.stride = max(int(stride), 1)
        self.block_rows = max(int(block_rows), 1)
        self._rows: dict[int, dict[int, LaneRow]] = {}

    def row(self, lanelet: int, row: int) -> LaneRow:
        """The obstacles in lanelet ``lanelet``'s lane at replay row ``row`` (clipped to the
        table); the rows ``row``, ``row + stride``, ... (``block_rows`` of them) are computed
        together on the first request."""
        row = min(row, self.replay.steps - 1)
        rows = self._rows.setdefault(lanelet, {})
        found = rows.get(row)
        if found is None:
            self._fill(lanelet, row, rows)
            found = rows[row]
        return found

    def _fill(self, lanelet: int, first: int, rows: dict[int, LaneRow]) -> None:
        r = self.replay
        block = [k for k in range(first, min(first + self.block_rows * self.stride, r.steps),
                                  self.stride) if k not in rows]
        lane = self.network.lane_polyline(lanelet)
        x, y = r.x[block], r.y[block]
        s, d = lane.project_many(np.stack([x.ravel(), y.ravel()], axis=1))
        s, d = s.reshape(x.shape), d.reshape(x.shape)
        along = self.speeds()[block] * np.cos(r.yaw[block] - lane.headings(s))
        keep = r.present[block] & (np.abs(d) < LANE_HALF_WIDTH)
        for i, k in enumerate(block):
            m = keep[i]
            rows[k] = LaneRow(np.flatnonzero(m), s[i][m].tolist(), d[i][m].tolist(),
                              along[i][m].tolist(), self.lengths[m].tolist())
