"""Lanes of a lanelet network as centre-line polylines: projection into a lane's frame, the
route to the goal, the lanes beside a lanelet. Plain arrays and ids; the file reader
(reader.py) fills ``LaneletInfo`` from commonroad-io's lanelets."""

from __future__ import annotations

import bisect
import copy
import heapq
import math
from dataclasses import dataclass

import numpy as np


class Polyline:
    """A path through points (N x 2, m): arc length, projection, heading and curvature."""

    def __init__(self, points: np.ndarray):
        pts = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6])
        pts = pts[keep]
        if len(pts) < 2:
            raise ValueError("a polyline needs two distinct points")
        self.points = pts
        seg = np.diff(pts, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.seg_dir = seg / self.seg_len[:, None]
        self.s = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.heading_seg = np.arctan2(self.seg_dir[:, 1], self.seg_dir[:, 0])
        # Curvature at the vertices from the change of heading over the neighbouring segments.
        turn = np.angle(np.exp(1j * np.diff(self.heading_seg)))
        span = 0.5 * (self.seg_len[:-1] + self.seg_len[1:])
        kappa = np.concatenate([[0.0], turn / span, [0.0]]) if len(turn) else np.zeros(2)
        if len(kappa) > 2:
            kappa[0], kappa[-1] = kappa[1], kappa[-2]
        self.kappa = kappa
        self._pts = pts[:-1].tolist()
        self._dirs = self.seg_dir.tolist()
        self._lens = self.seg_len.tolist()
        self._s = self.s.tolist()
        self._heading = self.heading_seg.tolist()
        self._hint: int | None = None  # the last projection's segment (None: search them all)
        self.lanelet: int | None = None  # the lanelet whose lane_polyline this is (default reach)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def project(self, x: float, y: float) -> tuple[float, float]:
        """(s [m] along the line, signed offset d [m], left +) of the nearest point; beyond the
        ends the end segments extend straight. Searches a few segments around the last answer
        first (plain floats, cheap in the control loop), all of them on the line's first
        projection (a line that curves back has a nearer point far from its start) and when
        the nearest lies at that window's edge."""
        n = len(self.seg_len)
        if self._hint is None:
            i = self._nearest(x, y, 0, n)
        else:
            lo_i, hi_i = max(self._hint - 2, 0), min(self._hint + 6, n)
            i = self._nearest(x, y, lo_i, hi_i)
            if (i == lo_i and i > 0) or (i == hi_i - 1 and i < n - 1):
                i = self._nearest(x, y, 0, n)
        self._hint = i
        px, py = self._pts[i]
        dx, dy = self._dirs[i]
        rx, ry = x - px, y - py
        t = rx * dx + ry * dy
        if i > 0:
            t = max(t, 0.0)
        if i < n - 1:
            t = min(t, self._lens[i])
        return self._s[i] + t, dx * ry - dy * rx

    def _nearest(self, x: float, y: float, lo: int, hi: int) -> int:
        best, best_d = lo, math.inf
        pts, dirs, lens = self._pts, self._dirs, self._lens
        for i in range(lo, hi):
            px, py = pts[i]
            dx, dy = dirs[i]
            t = (x - px) * dx + (y - py) * dy
            t = 0.0 if t < 0.0 else min(t, lens[i])
            ex, ey = px + t * dx - x, py + t * dy - y
            d2 = ex * ex + ey * ey
            if d2 < best_d:
                best, best_d = i, d2
        return best

    def project_many(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``project`` for M points (M x 2): (s, d) arrays."""
        if len(xy) == 0:
            return np.zeros(0), np.zeros(0)
        p0 = self.points[:-1]
        rel = xy[:, None, :] - p0[None, :, :]  # M x S x 2
        t = np.einsum("msj,sj->ms", rel, self.seg_dir)
        tc = np.clip(t, 0.0, self.seg_len[None, :])
        near = p0[None] + tc[..., None] * self.seg_dir[None]
        dist = np.linalg.norm(near - xy[:, None, :], axis=2)
        i = np.argmin(dist, axis=1)
        m = np.arange(len(xy))
        lo = np.where(i == 0, -np.inf, 0.0)
        hi = np.where(i == len(self.seg_len) - 1, np.inf, self.seg_len[i])
        ti = np.clip(t[m, i], lo, hi)
        d = self.seg_dir[i]
        r = rel[m, i]
        cross = d[:, 0] * r[:, 1] - d[:, 1] * r[:, 0]
        return self.s[i] + ti, cross

    def _segment(self, s: float) -> int:
        i = bisect.bisect_right(self._s, s) - 1  # searchsorted(s, side="right") - 1
        return min(max(i, 0), len(self._lens) - 1)

    def headings(self, s: np.ndarray) -> np.ndarray:
        """``heading`` at many arc lengths."""
        i = np.clip(self.s.searchsorted(s, side="right") - 1, 0, len(self.seg_len) - 1)
        return self.heading_seg[i]

    def point(self, s: float) -> tuple[float, float]:
        i = self._segment(s)
        p = self.points[i] + (s - self.s[i]) * self.seg_dir[i]
        return float(p[0]), float(p[1])

    def heading(self, s: float) -> float:
        """The path's heading [rad] at s: that of the segment holding s (constant along it)."""
        return self._heading[self._segment(s)]

    def curvature(self, s: float) -> float:
        """Curvature [1/m] at s, interpolated between the vertices (left turns +)."""
        return float(np.interp(s, self.s, self.kappa))


@dataclass
class LaneletInfo:
    """One lanelet's links and centre line (ids are the file's)."""

    id: int
    center: np.ndarray  # N x 2, m
    left: np.ndarray
    right: np.ndarray
    successors: tuple[int, ...]
    predecessors: tuple[int, ...]
    left_same: int | None  # the adjacent lanelet to the left in the same direction
    right_same: int | None
    speed_limit: float | None = None  # m/s, the lowest of its speed-limit signs (None: none)


class LaneNetwork:
    """The lanelets, their links, the goal's lanelets and each lanelet's cost to the goal
    (lane changes needed, then metres driven)."""

    LANE_CHANGE_COST = 1000.0  # m-equivalent of one lane change in the route search

    def __init__(self, lanelets: dict[int, LaneletInfo], goal_lanelets: set[int]):
        self.lanelets = lanelets
        self.goal_lanelets = goal_lanelets
        self.length = {k: float(np.sum(np.linalg.norm(np.diff(ll.center, axis=0), axis=1)))
                       for k, ll in lanelets.items()}
        self.cost = self._costs()
        self._lanes: dict[tuple[int, float, float], Polyline] = {}

    def _costs(self) -> dict[int, float]:
        """Dijkstra backwards from the goal lanelets over predecessors (the driven length) and
        same-direction neighbours (a lane change); without goal lanelets every cost is 0."""
        if not self.goal_lanelets:
            return dict.fromkeys(self.lanelets, 0.0)
        cost = dict.fromkeys(self.lanelets, math.inf)
        heap = [(0.0, k) for k in self.goal_lanelets if k in self.lanelets]
        for _, k in heap:
            cost[k] = 0.0
        heapq.heapify(heap)
        while heap:
            c, k = heapq.heappop(heap)
            if c > cost[k]:
                continue
            ll = self.lanelets[k]
            moves = [(p, self.length.get(p, 0.0)) for p in ll.predecessors]
            for k2, ll2 in self.lanelets.items():
                if ll2.left_same == k or ll2.right_same == k:
                    moves.append((k2, self.LANE_CHANGE_COST))
            for nxt, w in moves:
                if nxt in cost and c + w < cost[nxt]:
                    cost[nxt] = c + w
                    heapq.heappush(heap, (c + w, nxt))
        return cost

    def lane_changes_to_goal(self, k: int) -> float:
        """Lane changes still needed from lanelet ``k`` (inf where the goal cannot be reached)."""
        c = self.cost.get(k, math.inf)
        return math.floor(c / self.LANE_CHANGE_COST) if math.isfinite(c) else math.inf

    def next_lanelet(self, k: int) -> int | None:
        """The successor on the route (the cheapest), or None at the network's end."""
        succ = [s for s in self.lanelets[k].successors if s in self.lanelets]
        if not succ:
            return None
        return min(succ, key=lambda s: (self.cost.get(s, math.inf), s))

    def lane_polyline(self, k: int, ahead: float = 200.0, behind: float = 60.0) -> Polyline:
        """The centre line of lanelet ``k`` with its predecessors (up to ``behind`` m) and its
        route successors (up to ``ahead`` m past the lanelet's end: a lanelet can be longer
        than a forecast's reach, and one near its end looks past it): a new Polyline each call
        (its projection starts its search afresh), built once per (k, ahead, behind) and copied;
        with the default reach its ``lanelet`` is ``k``."""
        key = (k, ahead, behind)
        line = self._lanes.get(key)
        if line is None:
            line = self._lanes[key] = self._lane_polyline(k, ahead, behind)
            if (ahead, behind) == (200.0, 60.0):
                line.lanelet = k
        return copy.copy(line)

    def _lane_polyline(self, k: int, ahead: float, behind: float) -> Polyline:
        parts = [self.lanelets[k].center]
        total, cur, seen = 0.0, k, {k}
        while total < ahead:
            nxt = self.next_lanelet(cur)
            if nxt is None or nxt in seen:
                break
            parts.append(self.lanelets[nxt].center[1:])
            total += self.length[nxt]
            cur = nxt
            seen.add(nxt)
        back, cur = 0.0, k
        while back < behind:
            pred = [p for p in self.lanelets[cur].predecessors if p in self.lanelets and p not in seen]
            if not pred:
                break
            cur = min(pred)
            parts.insert(0, self.lanelets[cur].center[:-1])
            back += self.length[cur]
            seen.add(cur)
        return Polyline(np.concatenate(parts))

    def outermost(self, k: int, side: str) -> int:
        """The last same-direction lanelet to the left or right of ``k``."""
        seen = {k}
        while True:
            ll = self.lanelets[k]
            nxt = ll.left_same if side == "left" else ll.right_same
            if nxt is None or nxt not in self.lanelets or nxt in seen:
                return k
            seen.add(nxt)
            k = nxt
