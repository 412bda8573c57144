"""The neighbours of the ego from the projections kept per lanelet and replay row
(CommonRoadEnv.neighbours, envs/commonroad/traffic.py) against the reference that projects
every obstacle afresh (neighbours_reference), at every call of rule episodes on recorded
files."""

from __future__ import annotations

import copy
import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.commonroad.lanes import Polyline
from hrl_mujoco.studies.commonroad_study import run_episode

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"


class _Compared(CommonRoadEnv):
    """Every neighbours() answer checked against the reference on a copy of the lane (the
    same search start), and the lane's search start after both compared."""

    def __init__(self, *args, **kwargs):
        self.calls = self.found = self.fast = 0
        super().__init__(*args, **kwargs)

    def neighbours(self, ego, lane):
        if lane is None:
            return super().neighbours(ego, lane)
        twin = copy.copy(lane)
        got = super().neighbours(ego, lane)
        want = self.neighbours_reference(ego, twin)
        assert got == want, (self.physics.step_index, got, want)
        assert lane._hint == twin._hint
        self.calls += 1
        self.fast += lane.lanelet is not None
        self.found += sum(car is not None for car in got)
        return got


def _env(path, **kw) -> _Compared:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _Compared(scenario=path, **kw)


@pytest.mark.parametrize("name,dynamics", [("USA_US101-4_1_T-1.xml", "mujoco"),
                                           ("ZAM_Merge-1_1_T-1.xml", "single_track"),
                                           ("FRA_Anglet-1_1_T-1.xml", "kinematic")])
def test_neighbours_equal_the_reference_on_recorded_episodes(name, dynamics):
    env = _env(SET / name, dynamics=dynamics)
    for seed in (0, 1):
        run_episode(env, seed)
    assert env.calls > 50 and env.fast == env.calls
    assert env.found > 20  # vehicles were met, not only empty lanes compared


def test_neighbours_equal_the_reference_away_from_the_start():
    """The ego placed at 40 poses along and across the US101-4_1 lanes, at 40 replay rows:
    every lane's (ahead, behind) equal to the reference's, with vehicles in most."""
    env = _env(SET / "USA_US101-4_1_T-1.xml")
    env.reset(seed=0)
    net = env.scenario.network
    rng = np.random.default_rng(3)
    found, before = 0, env.calls
    for _ in range(40):
        k = int(rng.choice(list(net.lanelets)))
        lane = net.lane_polyline(k)
        s = float(rng.uniform(0.0, lane.length))
        x, y = lane.point(s)
        x += float(rng.normal(0.0, 1.5))
        env.physics._step_index = int(rng.integers(0, env.physics.replay.steps))
        ego = env.physics.ego()
        ego = dataclasses.replace(ego, x=x, y=y, speed=float(rng.uniform(0.0, 30.0)))
        for j in net.lanelets:
            got = env.neighbours(ego, net.lane_polyline(j))
            found += sum(car is not None for car in got)
    assert env.calls - before == 40 * len(net.lanelets)
    assert found > 100


def test_lane_polyline_copies_equal_a_fresh_build():
    env = _env(SET / "DEU_A9-3_1_T-1.xml")
    net = env.scenario.network
    for k in list(net.lanelets)[:10]:
        a, b = net.lane_polyline(k), net._lane_polyline(k, 200.0, 60.0)
        assert a is not net.lane_polyline(k) and a.lanelet == k and b.lanelet is None
        for name in ("points", "s", "kappa", "heading_seg"):
            assert np.array_equal(getattr(a, name), getattr(b, name))
        a.project(*a.point(0.5 * a.length))
        assert net.lane_polyline(k)._hint is None  # a copy starts its own search
    line = Polyline(np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert line.lanelet is None and math.isclose(line.project(5.0, 1.0)[1], 1.0)


def test_segment_lookup_equals_searchsorted():
    """Polyline._segment (bisect on the arc lengths) against numpy's searchsorted, at the
    vertices, between them, beyond both ends and at nan / inf."""
    env = _env(SET / "ZAM_Merge-1_1_T-1.xml")
    rng = np.random.default_rng(5)
    checked = 0
    for k in env.scenario.network.lanelets:
        line = env.scenario.network.lane_polyline(k)
        points = np.concatenate([rng.uniform(-20.0, line.length + 20.0, 200), line.s,
                                 [np.nan, -np.inf, np.inf]])
        for s in points.tolist():
            i = min(max(int(line.s.searchsorted(s, side="right")) - 1, 0), len(line.seg_len) - 1)
            assert line._segment(s) == i and line.heading(s) == float(line.heading_seg[i])
            checked += 1
    assert checked > 1000


def test_diverged_reads_each_fault_warning():
    import mujoco

    env = _env(SET / "ZAM_Tutorial-1_1_T-1.xml")
    env.reset(seed=0)
    phys = env.physics
    assert not phys.diverged()
    faults = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_CONTACTFULL,
              mujoco.mjtWarning.mjWARN_CNSTRFULL)
    for w in range(len(phys.data.warning)):
        phys.data.warning.number[w] = 2
        assert phys.diverged() == (w in [int(f) for f in faults])
        phys.data.warning.number[w] = 0
