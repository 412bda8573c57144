"""The PDM planner (hrl_mujoco/agent/commonroad_planner.py) on the committed scenario files."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from commonroad.common.util import Interval

from hrl_mujoco.agent.commonroad_planner import PdmPlanner, best, pdm_planner, proposals
from hrl_mujoco.agent.planner_forecast import Motion, first_contact
from hrl_mujoco.agent.planner_goal import GoalTarget, window_miss
from hrl_mujoco.agent.planner_speed import allowed_speed
from hrl_mujoco.agent.planner_traffic import Traffic
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.commonroad_study import run_episode

SCENES = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
TUTORIAL = SCENES / "ZAM_Tutorial-1_1_T-1.xml"
MERGE = SCENES / "ZAM_Merge-1_1_T-1.xml"


def _env(path: Path) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, config=ScenarioConfig.from_overrides(
            dynamics="kinematic"))


def _planner_env(path: Path, **fields) -> CommonRoadEnv:
    """The env of ``path`` with the planner's control fields and ``fields``."""
    from hrl_mujoco.agent.commonroad_planner import planner_config

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return CommonRoadEnv(scenario=path, config=planner_config(
            ScenarioConfig.from_overrides(**fields)))


@pytest.mark.parametrize("path", [TUTORIAL, MERGE], ids=lambda p: p.stem)
def test_reaches_the_goal_on_the_kinematic_model(path):
    record = run_episode(_env(path), 0, PdmPlanner())
    assert record["termination"] == "goal"


def test_same_seed_same_episode():
    first, second = _env(MERGE), _env(MERGE)
    run_episode(first, 3, PdmPlanner())
    run_episode(second, 3, PdmPlanner())
    assert first.trajectory == second.trajectory
    assert first.termination == second.termination


def _standing_car_ahead(env: CommonRoadEnv, gap: float) -> None:
    """The file's one recorded car moved to stand in the ego's lane, ``gap`` m ahead of the
    ego's front bumper, for the whole replay."""
    ego, r = env.physics.ego(), env.physics.replay
    length = env.scenario.obstacles[0].length
    r.x[:, 0] = ego.x + env.physics.ego_half_extents[0] + gap + 0.5 * length
    r.y[:, 0] = ego.y
    r.yaw[:, 0] = ego.yaw
    r.present[:, 0] = True
    env._near_key = None  # the neighbours' cache of the replay's row


def test_a_standing_car_ahead_is_passed_or_stopped_for():
    env = _env(TUTORIAL)
    env.reset(seed=0)
    _standing_car_ahead(env, 60.0)  # at 22 m/s: IDM's comfortable braking needs about 60 m
    for _ in range(30):
        _, _, terminated, truncated, _ = env.drive(pdm_planner(env))
        if terminated or truncated:
            break
    assert env.termination in (None, "timeout", "goal")
    assert env.termination == "goal" or env.physics.ego().speed < 0.5


def test_when_every_proposal_collides_the_latest_contact_is_chosen():
    env = _env(TUTORIAL)
    env.reset(seed=0)
    _standing_car_ahead(env, 8.0)  # 22 m/s: no braking within 6 m/s^2 stops in 8 m
    scored = proposals(env)
    assert all(p.contact_time < math.inf and p.score == 0.0 for p in scored)
    assert best(scored).contact_time == max(p.contact_time for p in scored)


def test_a_goal_window_ahead_makes_it_slow_down_rather_than_arrive_early():
    env = _env(TUTORIAL)
    sc = env.scenario
    # The goal: 10 m of the ego's lane 85 m ahead, reached at time steps 80-81 (8 s): at its
    # 22 m/s the ego would be there at about 4 s.
    sc.goal_areas = [shapely.box(100.0, -1.75, 110.0, 1.75)]
    sc.goal.state_list[0].time_step = Interval(80, 81)
    sc.last_time_step = 81
    env.reset(seed=0)
    env.physics.replay.present[:, 0] = False  # the file's car, which cuts in, left out
    speeds = []
    for _ in range(6):
        speeds.append(env.physics.ego().speed)
        plan = pdm_planner(env)
        assert plan.lanelet == env.lanelet  # it follows the lane
        env.drive(plan)
    assert speeds[0] - speeds[-1] > 2.0


def test_it_slows_for_a_bend_before_it():
    env = _env(TUTORIAL)
    env.reset(seed=0)
    lane = env.lane
    # A circle of radius 20 m after 100 m of straight: at most sqrt(2.5 * 20) ~ 7.1 m/s in
    # it; 40 m before it, braking at 2 m/s^2 allows sqrt(7.1^2 + 2 * 2 * 40) ~ 14.5 m/s.
    from hrl_mujoco.envs.commonroad.lanes import Polyline

    angle = np.linspace(0.0, np.pi, 60)
    straight = np.stack([np.linspace(-100.0, 0.0, 50), np.zeros(50)], axis=1)
    bend = np.stack([20.0 * np.sin(angle[1:]), 20.0 - 20.0 * np.cos(angle[1:])], axis=1)
    lane = Polyline(np.concatenate([straight, bend]))
    assert allowed_speed(lane, 100.0 + 10.0) == pytest.approx(math.sqrt(2.5 * 20.0), rel=0.05)
    assert allowed_speed(lane, 60.0) == pytest.approx(14.5, rel=0.05)
    assert allowed_speed(lane, 0.0) == pytest.approx(math.sqrt(2.5 * 20.0 + 2.0 * 2.0 * 100.0),
                                                     rel=0.05)


def test_window_miss_counts_early_and_late_arrivals():
    times = np.array([0.0, 1.0, 2.0])
    target = GoalTarget((20.0, 30.0), (5.0, 6.0), None)
    fast = window_miss(np.array([0.0, 10.0, 20.0]), np.full(3, 10.0), times, target)
    paced = window_miss(np.array([0.0, 5.0, 10.0]), np.full(3, 5.0), times, target)
    slow = window_miss(np.array([0.0, 1.0, 2.0]), np.full(3, 1.0), times, target)
    assert fast == pytest.approx(50.0 - 30.0)  # at 50 m when the window opens
    assert paced == 0.0  # 25 m at 5 s
    assert slow == pytest.approx(20.0 - 6.0)  # 6 m when it closes


def _one_car(x: float, y: float, yaw: float) -> Traffic:
    one = np.array([[1.0]])
    return Traffic(one * x, one * y, one * yaw, np.array([[True]]), np.array([4.0]),
                   np.array([2.0]))


def _ego_at_origin() -> Motion:
    zero = np.zeros(1)
    return Motion(zero, zero, zero, zero, zero, zero, math.inf, True)


@pytest.mark.parametrize(("x", "y", "yaw", "touches"), [
    (3.9, 0.0, 0.0, True),  # nose to tail, 0.1 m overlap
    (4.1, 0.0, 0.0, False),  # 0.1 m apart
    (3.9, 1.3, math.radians(150.0), False),  # oncoming, beside: apart on its own axes only
    (3.0, 0.5, math.radians(150.0), True),
])
def test_the_contact_test_separates_rotated_boxes(x, y, yaw, touches):
    # The ego: 4 m x 2 m at the origin, heading +x.
    contact = first_contact(_ego_at_origin(), _one_car(x, y, yaw), (2.0, 1.0))
    assert (contact is not None) == touches


def test_evaluate_and_benchmark_run_it_by_name(tmp_path, capsys):
    from hrl_mujoco.cli import main

    report = tmp_path / "eval.json"
    assert main(["evaluate", "--scenario", str(TUTORIAL), "--dynamics", "kinematic",
                 "--episodes", "1", "--method", "pdm-planner", "--quiet",
                 "--json", str(report)]) == 0
    metrics = json.loads(report.read_text())
    assert metrics["method"] == "pdm-planner"
    assert metrics["per_episode"][0]["termination"] == "goal"
    out = tmp_path / "bench"
    assert main(["benchmark", "--scenario", str(TUTORIAL), "--dynamics", "kinematic",
                 "--method", "pdm-planner", "--workers", "1", "--quiet",
                 "--out", str(out)]) == 0
    record = json.loads((out / "records.jsonl").read_text().splitlines()[0])
    assert (record["method"], record["termination"]) == ("pdm-planner", "goal")


@pytest.mark.parametrize("argv", [
    ["evaluate", "--method", "pdm-planner", "--episodes", "1"],  # the lane change task
    ["benchmark", "--scenario", str(TUTORIAL), "--method", "pdm-planner", "--checkpoint",
     "RUN", "--out", "OUT"],
])
def test_a_misplaced_method_is_one_line_exit_2(tmp_path, capsys, argv, monkeypatch):
    from hrl_mujoco.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pdm-planner" in err[0], err
    assert not (tmp_path / "OUT").exists()


@pytest.mark.parametrize(("extra", "method"), [([], "pdm-planner"),
                                               (["--method", "commonroad-rule"], "commonroad-rule")])
def test_the_planner_is_the_default_on_scenario_files(tmp_path, extra, method):
    from hrl_mujoco.cli import main

    report = tmp_path / "eval.json"
    assert main(["evaluate", "--scenario", str(TUTORIAL), "--dynamics", "kinematic",
                 "--episodes", "1", "--quiet", "--json", str(report), *extra]) == 0
    assert json.loads(report.read_text())["method"] == method


def test_a_lane_change_method_on_scenario_files_is_one_line_exit_2(tmp_path, capsys):
    from hrl_mujoco.cli import main

    assert main(["evaluate", "--scenario", str(TUTORIAL), "--method", "slot-pid",
                 "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pdm-planner, commonroad-rule" in err[0], err


def test_a_goal_stretch_shorter_than_a_forecast_sample_is_met_at_the_goal_tests():
    from hrl_mujoco.agent.planner_goal import reached_at

    times = np.arange(21) * 0.2
    s = 18.0 * times  # 3.6 m per sample: the samples at 36.0 and 39.6 m straddle the stretch
    speed = np.full_like(times, 18.0)
    goal = GoalTarget((37.0, 38.5), (0.0, 4.0), (17.0, 19.0))
    assert reached_at(s, speed, times, goal) is None
    checks = np.arange(41) * 0.1  # the file's time steps: 37.8 m at 2.1 s
    assert reached_at(s, speed, times, goal, checks) == 11  # the first sample at or after it
    assert reached_at(s, speed, times, GoalTarget((37.0, 38.5), (0.0, 2.0), None), checks) is None



def test_a_forecast_short_of_the_goal_when_its_window_ends_is_late():
    from hrl_mujoco.agent.planner_goal import ARRIVAL_MARGIN, arrives_late

    times = np.arange(21) * 0.2
    s = 10.0 * times  # 40 m at 4 s, then 10 m/s held
    speed = np.full_like(times, 10.0)
    assert arrives_late(s, speed, times, GoalTarget((60.0, 70.0), (0.0, 5.0), None))
    # At 60 m only as the window ends: late by the margin; half a second earlier: in time.
    assert arrives_late(s, speed, times, GoalTarget((60.0, 70.0), (0.0, 6.0), None))
    assert not arrives_late(s, speed, times, GoalTarget((60.0, 70.0),
                                                        (0.0, 6.0 + ARRIVAL_MARGIN), None))
    # A window shorter than the margin: inside it by its start.
    assert not arrives_late(s, speed, times, GoalTarget((60.0, 70.0), (6.0, 6.2), None))
    assert not arrives_late(s, speed, times, GoalTarget(None, (0.0, 1.0), None))
    assert not arrives_late(s, speed, times, GoalTarget((60.0, 60.0), (0.0, 5.0), None, 3.0))


def test_a_harder_free_acceleration_reaches_the_target_sooner():
    from hrl_mujoco.agent.planner_speed import IDM_ACCEL, idm_accel

    assert idm_accel(5.0, 20.0, None, 0.0, 2.5) > idm_accel(5.0, 20.0, None, 0.0) > 0.0
    assert idm_accel(5.0, 20.0, None, 0.0) == idm_accel(5.0, 20.0, None, 0.0, IDM_ACCEL)


REAL = Path(__file__).resolve().parents[2] / "results" / "commonroad" / "benchmark" / "set" / "real"


def test_at_a_fork_the_proposals_follow_the_branch_to_the_goal():
    from hrl_mujoco.agent.commonroad_planner import own_lanelet

    # DEU_Ffb-2_1: lanelet 50195 forks into 50209 (to the goal) and 50211 (no way to it);
    # half a second on, the ego lies on both branches.
    env = _env(REAL / "DEU_Ffb-2_1_T-1.xml.gz")
    env.reset(seed=0)
    env.drive(pdm_planner(env))
    ego, net = env.physics.ego(), env.scenario.network
    env.lanelet, env.lane = 50211, net.lane_polyline(50211)  # the branch off the route
    assert math.isinf(net.lane_changes_to_goal(50211))
    k, lane = own_lanelet(env, ego)
    assert (k, lane.lanelet) == (50209, 50209)
    assert {p.lanelet for p in proposals(env) if p.option == 0} == {50209}
    env.lanelet, env.lane = 50209, net.lane_polyline(50209)  # on the route: kept
    assert own_lanelet(env, ego)[0] == 50209


def test_a_vehicle_held_behind_its_recording_is_forecast_from_where_it_is():
    from types import SimpleNamespace

    from hrl_mujoco.agent.planner_traffic import _on_schedule

    # Recorded: 10 m/s along x from x = 0 at 0 s; at 3 s it is at 20 m, 10 m behind.
    times = np.arange(0.0, 8.01, 0.1)
    track = SimpleNamespace(times=times, x=10.0 * times, y=np.zeros_like(times),
                            yaw=np.zeros_like(times))
    x, y, _, present = _on_schedule(track, 20.0, 0.0, 3.0, np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(x, [20.0, 30.0, 40.0], atol=1e-6)  # its recording, 1 s late
    np.testing.assert_allclose(y, 0.0)
    assert present.all()
    # On schedule: its recording as it is.
    x, _, _, _ = _on_schedule(track, 30.0, 0.0, 3.0, np.array([0.0, 1.0]))
    np.testing.assert_allclose(x, [30.0, 40.0], atol=1e-6)


def test_where_every_proposal_meets_a_vehicle_an_emergency_stop_brakes_in_time():
    # DEU_Gar-1_1: the ego starts at 17 m/s 9 m behind a car at 10 m/s. Braking that builds
    # up at the comfort jerk limit (2.5 m/s^3) meets it in every proposal; an emergency
    # stop's (20 m/s^3) does not.
    def env_with(**fields):
        return _planner_env(REAL / "DEU_Gar-1_1_T-1.xml.gz", dynamics="kinematic", **fields)

    env = env_with()
    env.reset(seed=0)
    scored = proposals(env)
    assert all(p.contact_time < math.inf and not p.emergency for p in scored[:-1])
    assert scored[-1].emergency and scored[-1].target == 0.0
    assert best(scored) is scored[-1] and math.isinf(scored[-1].contact_time)
    assert run_episode(env, 0, PdmPlanner())["termination"] != "collision"
    # Emergency limits no higher than the comfort ones: no emergency stop, the contact.
    env = env_with(emergency_jerk=2.0, emergency_decel=6.0)
    env.reset(seed=0)
    assert not any(p.emergency for p in proposals(env))
    assert run_episode(env, 0, PdmPlanner())["termination"] == "collision"


def test_the_emergency_stop_brakes_up_to_the_emergency_decel():
    # RUS_Bicycle-4_1_T-1: a cyclist crosses the ego's lane 8 m ahead of its front at 10 m/s;
    # at the comfort bound's 6 m/s^2 every proposal meets it, the emergency stop at 9 m/s^2
    # does not in the forecast, and on MuJoCo the cyclist strikes the braking ego's side.
    def env_with(**fields):
        return _planner_env(REAL / "RUS_Bicycle-4_1_T-1.xml.gz", **fields)

    env = env_with()
    env.reset(seed=0)
    scored = proposals(env)
    stop = scored[-1]
    assert stop.emergency and math.isinf(stop.contact_time) and best(scored) is stop
    assert float(np.min(np.diff(stop.motion.speed))) == pytest.approx(-9.0 * 0.2, abs=1e-6)
    record = run_episode(env, 0, PdmPlanner())
    assert record["termination"] == "collision" and record["at_fault"] is False
    env = env_with(emergency_decel=6.0)  # the comfort bound's braking only: the ego's fault
    record = run_episode(env, 0, PdmPlanner())
    assert record["termination"] == "collision" and record["at_fault"] is True


def _circle_forecast(rear_axle: float, offset: float = 0.0) -> Motion:
    """A forecast at a steady 3 m/s along a left turn of radius 5 m, on the path ``offset`` m
    left of its centre line."""
    from hrl_mujoco.agent.planner_forecast import forecast, forecast_times
    from hrl_mujoco.agent.planner_traffic import in_lane_frame
    from hrl_mujoco.controllers.tracking import LanePath
    from hrl_mujoco.envs.commonroad.lanes import Polyline

    theta = np.linspace(0.0, 3.0, 601)
    lane = Polyline(np.stack([5.0 * np.cos(theta), 5.0 * np.sin(theta)], axis=1))
    times = forecast_times()
    empty = np.zeros((len(times), 0))
    cars = in_lane_frame(Traffic(empty, empty, empty, empty.astype(bool), np.zeros(0),
                                 np.zeros(0)), lane, times)
    return forecast(lane, cars, times, 1.0, offset, 3.0, 3.0, LanePath(1.0, offset, 1.0, offset),
                    (2.25, 0.9), (2.5, 6.0), rear_axle=rear_axle)


def test_the_forecast_footprint_points_out_of_a_tight_bend_by_the_rolling_sideslip():
    # A car rolling without sliding on a circle of radius R: its velocity at the footprint's
    # centre, b ahead of the rear axle, points atan(b / R) inside its heading.
    plain, rolling = _circle_forecast(0.0), _circle_forecast(1.35)
    np.testing.assert_allclose(plain.x, rolling.x)
    inside = np.angle(np.exp(1j * (plain.yaw - rolling.yaw)))
    np.testing.assert_allclose(inside[2:-2], math.atan(1.35 / 5.0), atol=0.02)
    # On a path 0.5 m to the left (inside the turn) the radius is 4.5 m.
    inner = _circle_forecast(1.35, offset=0.5)
    inside = np.angle(np.exp(1j * (_circle_forecast(0.0, offset=0.5).yaw - inner.yaw)))
    np.testing.assert_allclose(inside[2:-2], math.atan(1.35 / 4.5), atol=0.02)


def test_a_contact_while_the_ego_stands_is_not_its_fault():
    from hrl_mujoco.agent.commonroad_planner import (
        AT_FAULT_MULTIPLIER,
        STRUCK_MULTIPLIER,
        contact_multiplier,
    )

    # A vehicle meets the ego's front at sample 3: at fault while the ego moves, not while it
    # stands (the score's rule: ego_standing comes first).
    n = 6
    ahead = Traffic(np.full((n, 1), 4.0), np.zeros((n, 1)), np.full((n, 1), math.pi),
                    np.ones((n, 1), bool), np.array([4.5]), np.array([1.8]))

    def motion(speed: float) -> Motion:
        zero = np.zeros(n)
        return Motion(zero, zero, np.full(n, speed), zero, zero, zero, math.inf, True)

    times, half = np.arange(n) * 0.2, (2.25, 0.9)
    assert contact_multiplier(motion(2.0), ahead, (3, 0), times, half) == AT_FAULT_MULTIPLIER
    assert contact_multiplier(motion(0.0), ahead, (3, 0), times, half) == STRUCK_MULTIPLIER


def test_a_contact_from_behind_is_struck_only_inside_the_scores_rear_cone():
    from hrl_mujoco.agent.commonroad_planner import (
        AT_FAULT_MULTIPLIER,
        STRUCK_MULTIPLIER,
        contact_multiplier,
    )

    # A faster car 2.2 m to the left meets the ego's rear corner (USA_US101-1_1 with a lane
    # change): its centre 3.8 m behind the ego's is behind the ego's rear edge, but 137 deg
    # from the ego's heading seen from the rear axle, inside the score's 150 deg: a side
    # contact, the ego's fault while it changes lanes. Straight behind it is a rear strike.
    n = 6
    times, half = np.arange(n) * 0.2, (2.25, 0.9)

    def follower(across: float) -> Traffic:
        x = (-3.8 + 16.0 * times)[:, None]
        return Traffic(x, np.full((n, 1), across), np.zeros((n, 1)), np.ones((n, 1), bool),
                       np.array([5.5]), np.array([1.8]))

    zero = np.zeros(n)
    ego = Motion(zero, zero, np.full(n, 8.0), 16.0 * times, zero, zero, math.inf, True)
    assert contact_multiplier(ego, follower(2.2), (0, 0), times, half) == AT_FAULT_MULTIPLIER
    assert contact_multiplier(ego, follower(0.0), (0, 0), times, half) == STRUCK_MULTIPLIER


def test_where_the_centre_line_sweeps_off_a_narrow_turn_a_lateral_offset_keeps_on_the_road():
    from hrl_mujoco.agent.commonroad_planner import LATERAL_OFFSETS, planner_config, step_for

    # CHN_Sha-7_1: a junction turn in 2.5 m lanes, where the body's corners leave the road on
    # the centre line (the old planner's ending: off the road at 2 s, MuJoCo).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=REAL / "CHN_Sha-7_1_T-1.xml.gz",
                            config=planner_config(ScenarioConfig()))
    env.reset(seed=0)
    offsets = {0.0} | {side * o for o in LATERAL_OFFSETS for side in (1.0, -1.0)}
    kept_by_an_offset = 0
    while True:
        scored = proposals(env)
        own = [p for p in scored if p.option == 0 and not p.emergency]
        assert {round(p.path.y_end, 6) for p in own} == offsets
        centre = [p for p in own if p.path.y_end == 0.0]
        top = best(scored)
        if (all(p.terms["multiplier"] == 0.0 and math.isinf(p.contact_time) for p in centre)
                and top.score > 0.0):
            assert top.path.y_end != 0.0
            kept_by_an_offset += 1
        _, _, terminated, truncated, info = env.drive(step_for(env, top))
        if terminated or truncated:
            break
    assert kept_by_an_offset > 0
    assert info["termination"] == "goal"
