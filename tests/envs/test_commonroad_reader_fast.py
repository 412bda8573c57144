"""The recorded vehicles' trajectory states read from the XML tree
(envs/commonroad/trajectories.py) against commonroad-io's reading of the whole file, on every
file of the scenario set: every obstacle's times, positions, headings and speeds equal."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from hrl_mujoco.envs.commonroad import reader
from hrl_mujoco.envs.commonroad.trajectories import read_trajectories

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
FILES = sorted(SET.glob("*.xml"))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_fast_states_equal_commonroad_io(path, monkeypatch):
    fast = reader.read_scenario(path)
    with monkeypatch.context() as m:
        m.setattr(reader, "read_trajectories", lambda root: None)  # commonroad-io reads all
        full = reader.read_scenario(path)
    assert len(fast.obstacles) == len(full.obstacles) > 0
    for a, b in zip(fast.obstacles, full.obstacles):
        assert (a.id, a.kind, a.length, a.width, a.static) == (b.id, b.kind, b.length, b.width,
                                                               b.static)
        for name in ("times", "x", "y", "yaw", "speed"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (a.id, name)
    assert fast.start == full.start and fast.ignored == full.ignored
    assert fast.last_time_step == full.last_time_step and fast.goal_centre == full.goal_centre


def test_the_set_is_read_by_the_fast_path():
    """Every file of the set (2018b and 2020a) takes the fast path but DEU_A9-3_1, whose
    states are regions with orientation and velocity intervals (commonroad-io reads it)."""
    states, slow = 0, []
    for path in FILES:
        found = read_trajectories(ElementTree.parse(path).getroot())
        if found is None:
            slow.append(path.stem)
        else:
            states += sum(len(v) for v in found.values())
    assert slow == ["DEU_A9-3_1_T-1"]
    assert states > 2000


def test_another_state_form_falls_back_to_commonroad_io():
    root = ElementTree.parse(SET / "USA_US101-4_1_T-1.xml").getroot()
    assert read_trajectories(root) is not None
    state = root.find("dynamicObstacle/trajectory/state")
    exact = state.find("velocity/exact")
    state.find("velocity").remove(exact)
    for tag, text in (("intervalStart", "1.0"), ("intervalEnd", "2.0")):
        ElementTree.SubElement(state.find("velocity"), tag).text = text
    assert read_trajectories(root) is None
    state.remove(state.find("velocity"))
    assert read_trajectories(root) is None
