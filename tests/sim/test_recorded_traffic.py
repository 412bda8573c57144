"""Recorded traffic (hrl_mujoco/sim/recorded_traffic.py): the replay as the env made it, the
reactive traffic equal to it while the ego is off every path, and IDM's behaviour behind an ego
standing on a path (stop at the standstill gap, the follower behind), the snap back onto the
schedule, static obstacles, and rows that stay written."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hrl_mujoco.envs.commonroad.reader import read_scenario
from hrl_mujoco.envs.commonroad.replay import make_replay, replay_speeds
from hrl_mujoco.sim.interface import RecordedTraffic
from hrl_mujoco.sim.recorded_traffic import (
    EgoFootprint,
    IDMParams,
    ReactiveTraffic,
    ReplayTraffic,
    idm_acceleration,
)
from hrl_mujoco.sim.road_network import NetworkPhysics, NetworkSceneSpec

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
HIGHWAY = SET / "USA_US101-4_1_T-1.xml"
DT = 0.005  # s, the physics step
NSTEP = 10  # physics steps per control period
ROWS = ("x", "y", "yaw", "present", "pos", "quat")
FAR = EgoFootprint(1e5, 1e5, 0.0, 10.0, 2.3, 0.9)  # off every path
EGO_HALF = (2.3, 0.9)  # m, half length and half width of the test's ego


@dataclass
class Track:
    """A recorded track in the reader's form (RecordedTrack)."""

    kind: str
    length: float
    width: float
    static: bool
    times: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray


def straight(x0: float, speed: float, seconds: float, length: float = 4.5,
             y: float = 0.0, kind: str = "car") -> Track:
    """A car (or another ``kind``) along +x at a constant speed, recorded every 0.1 s."""
    t = np.arange(0.0, seconds + 1e-9, 0.1)
    n = len(t)
    return Track(kind, length, 1.8, False, t, x0 + speed * t, np.full(n, y), np.zeros(n),
                 np.full(n, speed))


def standing(x: float, y: float = 0.0) -> Track:
    """A static obstacle at (x, y)."""
    return Track("parkedVehicle", 4.0, 1.8, True, np.zeros(1), np.array([x]), np.array([y]),
                 np.zeros(1), np.zeros(1))


def episode(traffic: ReactiveTraffic, ego_at):
    """A whole episode a control period at a time, ``ego_at(k)`` the ego at row k; the rows."""
    rows = traffic.reset()
    k = 0
    while k < rows.steps - 1:
        traffic.advance(k, NSTEP, ego_at(k))
        k = traffic.rows_valid_until
    return rows


def bumper_gap(rows, i: int, lead_x: np.ndarray, half_i: float, half_lead: float) -> np.ndarray:
    """Bumper gap [m] along +x from car ``i`` to a leader at ``lead_x``."""
    return lead_x - rows.x[:, i] - half_i - half_lead


@pytest.fixture(scope="module")
def highway():
    scenario = read_scenario(HIGHWAY)
    return scenario, make_replay(scenario, DT)


def test_the_scene_shows_the_reactive_rows(highway):
    """NetworkPhysics steps with the table ReactiveTraffic writes: after each control period
    the obstacles' bodies stand at the rows of its end, held vehicles included."""
    scenario, replay = highway
    physics = NetworkPhysics(NetworkSceneSpec(scenario.lanelets, scenario.obstacle_geometry(),
                                              DT))
    head = next(j for j, o in enumerate(scenario.obstacles) if o.id == 422)
    o = scenario.obstacles[head]
    ego = EgoFootprint(float(o.x[-1]), float(o.y[-1]), float(o.yaw[-1]), 0.0, *EGO_HALF)
    traffic = ReactiveTraffic(scenario.obstacles, DT, replay.steps)
    rows = traffic.reset()
    st = scenario.start
    physics.reset(st.x, st.y, st.yaw, st.speed, st.yaw_rate, rows)
    for _ in range(int(2.0 / DT) // NSTEP):
        traffic.advance(physics.step_index, NSTEP, ego)
        physics.step(NSTEP)
        k = physics.step_index
        for j in (head, 0):
            x, y, yaw = physics.obstacle_pose(j)
            assert (x, y) == pytest.approx((rows.x[k, j], rows.y[k, j]), abs=1e-9)
            assert np.cos(yaw - rows.yaw[k, j]) == pytest.approx(1.0, abs=1e-12)
    assert (rows.x[:k + 1, head] != replay.x[:k + 1, head]).any()


def test_both_are_recorded_traffic():
    tracks = [straight(0.0, 10.0, 2.0)]
    assert isinstance(ReplayTraffic(tracks, DT, 100), RecordedTraffic)
    assert isinstance(ReactiveTraffic(tracks, DT, 100), RecordedTraffic)


def test_replay_rows_are_the_recorded_states_and_never_change(highway):
    scenario, replay = highway
    traffic = ReplayTraffic(scenario.obstacles, DT, replay.steps)
    rows = traffic.reset()
    for j, o in enumerate(scenario.obstacles):  # at each recorded time within the table
        for t, x, y, v in zip(o.times, o.x, o.y, o.speed):
            k = round(t / DT)
            if abs(k * DT - t) < 1e-9 and k < replay.steps:
                assert rows.present[k, j]
                assert abs(rows.x[k, j] - x) < 1e-9 and abs(rows.y[k, j] - y) < 1e-9
                assert abs(traffic.speeds()[k, j] - v) < 1e-9
    assert traffic.rows_valid_until == replay.steps - 1
    before = rows.x.copy()
    traffic.advance(0, NSTEP, FAR)
    assert np.array_equal(traffic.reset().x, before)


@pytest.mark.parametrize("path", sorted(SET.glob("*.xml")), ids=lambda p: p.stem)
def test_reactive_equals_replay_with_the_ego_away(path):
    scenario = read_scenario(path)
    replay = make_replay(scenario, DT)
    traffic = ReactiveTraffic(scenario.obstacles, DT, replay.steps)
    rows = episode(traffic, lambda k: FAR)
    assert traffic.rows_valid_until == replay.steps - 1
    for name in ROWS:
        assert np.array_equal(getattr(rows, name), getattr(replay, name)), name
    assert np.array_equal(traffic.speeds(), replay_speeds(scenario, DT, replay.steps))


def test_queue_on_the_highway_stops_behind_a_standing_ego(highway):
    """The ego standing where the head of the slow queue (vehicle 422) stood at the end of its
    recording: 422 stops behind it at the standstill gap, 427 behind 422; only the queue's
    vehicles leave their recordings; after reset the table is the recording again."""
    scenario, replay = highway
    index = {o.id: j for j, o in enumerate(scenario.obstacles)}
    head, follower = index[422], index[427]
    o = scenario.obstacles[head]
    ego = EgoFootprint(float(o.x[-1]), float(o.y[-1]), float(o.yaw[-1]), 0.0, *EGO_HALF)
    traffic = ReactiveTraffic(scenario.obstacles, DT, replay.steps)
    rows = episode(traffic, lambda k: ego)
    changed = {scenario.obstacles[c].id for c in np.flatnonzero((rows.x != replay.x).any(0))}
    assert {422, 427} <= changed <= {422, 427, 442, 451, 468, 475}

    def gap(i: int, x: np.ndarray, y: np.ndarray, half_lead: float) -> np.ndarray:
        centres = np.hypot(x - rows.x[:, i], y - rows.y[:, i])
        return centres - 0.5 * scenario.obstacles[i].length - half_lead

    to_ego = gap(head, np.full(rows.steps, ego.x), np.full(rows.steps, ego.y), EGO_HALF[0])
    to_head = gap(follower, rows.x[:, head], rows.y[:, head],
                  0.5 * scenario.obstacles[head].length)
    p = traffic.idm
    assert to_ego.min() > 0.0 and to_head[rows.present[:, follower]].min() > 0.0
    assert to_ego[-1] == pytest.approx(p.min_gap, abs=0.1)
    assert to_head[-1] == pytest.approx(p.min_gap, abs=0.1)
    rows = traffic.reset()
    for name in ROWS:
        assert np.array_equal(getattr(rows, name), getattr(replay, name)), name


def test_vehicle_stops_behind_a_standing_ego_and_its_follower_behind_it():
    p = IDMParams()
    lead, follower = straight(0.0, 10.0, 20.0), straight(-25.0, 10.0, 20.0)
    steps = int(30.0 / DT)
    traffic = ReactiveTraffic([lead, follower], DT, steps, p)
    ego_x = 100.0
    ego = EgoFootprint(ego_x, 0.0, 0.0, 0.0, *EGO_HALF)
    rows = episode(traffic, lambda k: ego)
    half = 0.5 * lead.length
    gap_lead = bumper_gap(rows, 0, np.full(steps, ego_x), half, EGO_HALF[0])
    gap_follower = bumper_gap(rows, 1, rows.x[:, 0], half, half)
    assert gap_lead.min() > 0.0 and gap_follower.min() > 0.0  # never an overlap
    assert gap_lead[-1] == pytest.approx(p.min_gap, abs=0.05)
    assert gap_follower[-1] == pytest.approx(p.min_gap, abs=0.05)
    assert np.abs(traffic.speeds()[-1]).max() < 0.01
    assert rows.present[-1].all()  # still there after their recordings' end


def test_vehicle_in_the_next_lane_keeps_its_recording():
    beside = straight(0.0, 10.0, 10.0, y=3.5)  # its centre 3.5 m from the ego's lane
    steps = int(10.0 / DT)
    traffic = ReactiveTraffic([beside], DT, steps)
    ego = EgoFootprint(40.0, 0.0, 0.0, 0.0, *EGO_HALF)
    rows = episode(traffic, lambda k: ego)
    assert np.array_equal(rows.x, ReplayTraffic([beside], DT, steps).reset().x)


def test_pedestrians_and_bicycles_replay_and_count_as_leaders():
    """A cyclist with the ego standing in front replays (nuPlan's open-loop kinds); the car
    behind it stops for the ego all the same, the cyclist not being held."""
    cyclist = straight(0.0, 5.0, 20.0, length=1.8, kind="bicycle")
    car = straight(-20.0, 5.0, 20.0)
    steps = int(20.0 / DT)
    traffic = ReactiveTraffic([cyclist, car], DT, steps)
    ego = EgoFootprint(30.0, 0.0, 0.0, 0.0, *EGO_HALF)
    rows = episode(traffic, lambda k: ego)
    replay = ReplayTraffic([cyclist, car], DT, steps).reset()
    assert np.array_equal(rows.x[:, 0], replay.x[:, 0])
    assert (rows.x[:, 1] != replay.x[:, 1]).any()
    gap = bumper_gap(rows, 1, np.full(steps, 30.0), 0.5 * car.length, EGO_HALF[0])
    assert gap.min() > 0.0 and gap[-1] == pytest.approx(IDMParams().min_gap, abs=0.05)


def test_held_vehicle_snaps_back_onto_its_schedule():
    """Recorded: 10 m/s to x = 40 m, a 36 s stand there, then on. The ego stands 30 m ahead
    for 2 s: the car brakes, falls behind, creeps up to its standing place and from there
    is the recording again, row for row."""
    t = np.arange(0.0, 60.0 + 1e-9, 0.1)
    x = np.interp(t, [0.0, 4.0, 40.0, 60.0], [0.0, 40.0, 40.0, 240.0])
    speed = np.gradient(x, t)
    car = Track("car", 4.5, 1.8, False, t, x, np.zeros_like(t), np.zeros_like(t), speed)
    steps = int(60.0 / DT)
    traffic = ReactiveTraffic([car], DT, steps)
    stand = EgoFootprint(30.0, 0.0, 0.0, 0.0, *EGO_HALF)
    leave_row = int(2.0 / DT)
    rows = episode(traffic, lambda k: stand if k < leave_row else FAR)
    replay = ReplayTraffic([car], DT, steps).reset()
    differs = np.flatnonzero(rows.x[:, 0] != replay.x[:, 0])
    assert differs.size > 0
    back = differs[-1] + 1
    assert back * DT < 40.0  # back on schedule before the recording moves on
    assert np.array_equal(rows.x[back:], replay.x[back:])
    assert (rows.x[:, 0] <= replay.x[:, 0] + 1e-9).all()  # never ahead of its recording


def test_vehicle_appears_at_its_recorded_time():
    car = straight(0.0, 10.0, 8.0)
    car.times = car.times + 2.0  # recorded from 2 s on
    steps = int(10.0 / DT)
    traffic = ReactiveTraffic([car], DT, steps)
    rows = episode(traffic, lambda k: EgoFootprint(50.0, 0.0, 0.0, 0.0, *EGO_HALF))
    replay = ReplayTraffic([car], DT, steps).reset()
    assert np.array_equal(rows.present[:, 0], replay.present[:, 0])  # present as recorded
    assert not rows.present[:int(2.0 / DT) - 1, 0].any()
    assert (rows.x[:, 0] != replay.x[:, 0]).any()


def test_held_vehicle_leaves_at_the_end_of_its_path():
    """Recorded: 10 m/s for 6 s, to x = 60 m. The ego stands at 40 m for 3 s: the car is
    behind its schedule when its recording ends, drives on to its path's end and leaves
    there, never past it."""
    car = straight(0.0, 10.0, 6.0)
    steps = int(12.0 / DT)
    traffic = ReactiveTraffic([car], DT, steps)
    stand = EgoFootprint(40.0, 0.0, 0.0, 0.0, *EGO_HALF)
    rows = episode(traffic, lambda k: stand if k < int(3.0 / DT) else FAR)
    present = rows.present[:, 0]
    assert present[int(6.5 / DT)] and not present[-1]  # present after its recorded end
    last = np.flatnonzero(present)[-1]
    assert (rows.x[present, 0] <= 60.0 + 1e-9).all()
    assert rows.x[last, 0] > 60.0 - 10.0 * NSTEP * DT  # gone once it got there
    assert not present[last + 1:].any()


def test_static_obstacle_never_moves():
    car, parked = straight(0.0, 10.0, 10.0), standing(60.0)
    steps = int(10.0 / DT)
    traffic = ReactiveTraffic([car, parked], DT, steps)
    ego = EgoFootprint(30.0, 0.0, 0.0, 0.0, *EGO_HALF)
    rows = episode(traffic, lambda k: ego)
    assert (rows.x[:, 0] != ReplayTraffic([car], DT, steps).reset().x[:, 0]).any()
    assert (rows.x[:, 1] == 60.0).all() and (rows.y[:, 1] == 0.0).all()
    assert rows.present[:, 1].all()


def test_rows_before_step_index_never_change():
    lead, follower = straight(0.0, 10.0, 10.0), straight(-25.0, 10.0, 10.0)
    steps = int(10.0 / DT)
    traffic = ReactiveTraffic([lead, follower], DT, steps)
    rows = traffic.reset()
    ego = EgoFootprint(60.0, 0.0, 0.0, 0.0, *EGO_HALF)
    k = 0
    while k < steps - 1:
        before = {name: getattr(rows, name)[:k + 1].copy() for name in ROWS}
        speeds = traffic.speeds()[:k + 1].copy()
        traffic.advance(k, NSTEP, ego)
        for name in ROWS:
            assert np.array_equal(getattr(rows, name)[:k + 1], before[name]), (name, k)
        assert np.array_equal(traffic.speeds()[:k + 1], speeds)
        k = traffic.rows_valid_until
    with pytest.raises(ValueError, match="valid up to row"):
        traffic.advance(k - NSTEP, NSTEP, ego)
    # Past the table's end (the physics holds its last row) there is nothing to write.
    final = rows.x.copy()
    traffic.advance(k + NSTEP, NSTEP, ego)
    assert traffic.rows_valid_until == steps - 1 and np.array_equal(rows.x, final)


def test_same_episode_twice_is_the_same():
    lead, follower = straight(0.0, 10.0, 10.0), straight(-25.0, 10.0, 10.0)
    steps = int(10.0 / DT)
    traffic = ReactiveTraffic([lead, follower], DT, steps)
    ego = EgoFootprint(60.0, 0.0, 0.0, 0.0, *EGO_HALF)
    first = episode(traffic, lambda k: ego).x.copy()
    assert np.array_equal(episode(traffic, lambda k: ego).x, first)


def test_idm_law():
    p = IDMParams()
    v = np.array([10.0])
    # Free road at the desired speed: no acceleration; from rest: the largest.
    assert idm_acceleration(p, v, v, np.array([np.inf]), v)[0] == 0.0
    assert idm_acceleration(p, np.array([0.0]), v, np.array([np.inf]), v)[0] == p.accel_max
    # At rest at the standstill gap behind a standing leader: no acceleration either way.
    zero = np.array([0.0])
    assert idm_acceleration(p, zero, v, np.array([p.min_gap]), zero)[0] == 0.0
    # Closing fast on a near leader: braking, capped at decel_max.
    assert idm_acceleration(p, v, v, np.array([5.0]), zero)[0] == -p.decel_max
    with pytest.raises(ValueError, match="IDMParams.decel_max"):
        IDMParams(decel_max=0.0)
