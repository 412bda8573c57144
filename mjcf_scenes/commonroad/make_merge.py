"""Writes ZAM_Merge-1_1_T-1.xml (beside this script) with commonroad-io's XML writer.

A straight one-lane main road (lanelets 1, 2, 3: 0-100, 100-200, 200-300 m along x, 3.5 m wide,
centre line y = 0) and an on-ramp: lanelet 11 curves from y = -20 m at x = 0 up beside the
main road (a smoothstep, centre line y = -3.5 m at x = 100), and lanelet 12, an acceleration
lane beside lanelet 2 (its right neighbour, same direction) from x = 100 to 200, where it ends.
A recorded car (id 101, 4.5 x 1.8 m) drives the main road at 20 m/s from x = 0; the ego
starts on the ramp at x = 10 m at 15 m/s. The goal: lanelet 3's part from x = 230 to 290 m (a 60 x 3.5 m rectangle) within
time steps 0-200 (dt 0.1 s).

    PYTHONHASHSEED=0 python mjcf_scenes/commonroad/make_merge.py

writes the committed file (with PYTHONHASHSEED=0 the tag and lanelet-type sets come out in
the same order; the date attribute is the day it runs).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

WIDTH = 3.5  # m
DT = 0.1  # s
STEPS = 200
CAR_START, CAR_SPEED = 0.0, 20.0  # m, m/s
EGO_X, EGO_SPEED = 10.0, 15.0  # m, m/s


def _bounds(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left and right bounds WIDTH / 2 off a centre line, along its normals."""
    d = np.gradient(centre, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
    return centre + 0.5 * WIDTH * normal, centre - 0.5 * WIDTH * normal


def _ramp_y(x: np.ndarray) -> np.ndarray:
    u = np.clip(x / 100.0, 0.0, 1.0)
    return -20.0 + 16.5 * u * u * (3.0 - 2.0 * u)


def build():
    import shapely
    from commonroad.common.util import Interval
    from commonroad.geometry.obstacle_shapes.rect_obstacle_shape import RectObstacleShape
    from commonroad.geometry.occupancy.rect_occupancy import RectOccupancy
    from commonroad.planning.goal import GoalRegion
    from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.lanelet import Lanelet, LaneletNetwork, LaneletType, LineMarking
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType
    from commonroad.scenario.scenario import Scenario, ScenarioID
    from commonroad.scenario.state import CustomState, InitialState, KSState
    from commonroad.scenario.trajectory import Trajectory

    scenario = Scenario(DT, ScenarioID(country_id="ZAM", map_name="Merge", map_id=1,
                                       configuration_id=1, obstacle_behavior="T",
                                       prediction_id=1))
    net = LaneletNetwork()
    xs = np.linspace(0.0, 100.0, 11)

    def straight(x0: float, y: float) -> np.ndarray:
        return np.stack([xs + x0, np.full_like(xs, y)], axis=1)

    main = {1: 0.0, 2: 100.0, 3: 200.0}
    for k, x0 in main.items():
        centre = straight(x0, 0.0)
        left, right = _bounds(centre)
        net.add_lanelet(Lanelet(
            left, centre, right, k, predecessor=[k - 1] if k > 1 else None,
            successor=[k + 1] if k < 3 else None,
            adjacent_right=12 if k == 2 else None,
            adjacent_right_same_direction=True if k == 2 else None,
            line_marking_left_vertices=LineMarking.SOLID,
            line_marking_right_vertices=LineMarking.DASHED if k == 2 else LineMarking.SOLID,
            lanelet_type={LaneletType.HIGHWAY, LaneletType.MAIN_CARRIAGE_WAY}))
    rx = np.linspace(0.0, 100.0, 41)
    centre = np.stack([rx, _ramp_y(rx)], axis=1)
    left, right = _bounds(centre)
    net.add_lanelet(Lanelet(left, centre, right, 11, successor=[12],
                            line_marking_left_vertices=LineMarking.SOLID,
                            line_marking_right_vertices=LineMarking.SOLID,
                            lanelet_type={LaneletType.HIGHWAY, LaneletType.ACCESS_RAMP}))
    centre = straight(100.0, -WIDTH)
    left, right = _bounds(centre)
    net.add_lanelet(Lanelet(left, centre, right, 12, predecessor=[11],
                            adjacent_left=2, adjacent_left_same_direction=True,
                            line_marking_left_vertices=LineMarking.DASHED,
                            line_marking_right_vertices=LineMarking.SOLID,
                            lanelet_type={LaneletType.HIGHWAY, LaneletType.ACCESS_RAMP}))
    scenario.add_objects(net)

    shape = RectObstacleShape(length=4.5, width=1.8)
    states = [KSState(time_step=k, position=np.array([CAR_START + CAR_SPEED * k * DT, 0.0]),
                      orientation=0.0, velocity=CAR_SPEED, steering_angle=0.0)
              for k in range(1, STEPS + 1)]
    car = DynamicObstacle(101, ObstacleType.CAR, shape,
                          InitialState(time_step=0, position=np.array([CAR_START, 0.0]),
                                       orientation=0.0, velocity=CAR_SPEED, yaw_rate=0.0,
                                       slip_angle=0.0, acceleration=0.0),
                          TrajectoryPrediction(Trajectory(1, states), shape))
    scenario.add_objects(car)

    y0, y1 = _ramp_y(np.array([EGO_X - 0.25, EGO_X + 0.25]))
    start = InitialState(time_step=0,
                         position=np.array([EGO_X, float(_ramp_y(np.array([EGO_X]))[0])]),
                         orientation=math.atan2(y1 - y0, 0.5),
                         velocity=EGO_SPEED, yaw_rate=0.0, slip_angle=0.0, acceleration=0.0)
    goal_area = RectOccupancy(rect_center=shapely.Point(260.0, 0.0), width=WIDTH, length=60.0,
                              orientation=0.0)
    goal = GoalRegion([CustomState(time_step=Interval(0, STEPS), position=goal_area)])
    problems = PlanningProblemSet([PlanningProblem(201, start, goal)])
    return scenario, problems


def write(out: Path) -> Path:
    from commonroad.common.writer.file_writer_interface import OverwriteExistingFile
    from commonroad.common.writer.file_writer_xml import XMLFileWriter
    from commonroad.scenario.scenario import Tag

    scenario, problems = build()
    XMLFileWriter(scenario, problems, author="hrl-mujoco", affiliation="hrl-mujoco",
                  source="mjcf_scenes/commonroad/make_merge.py (commonroad-io's XML writer)",
                  tags={Tag.HIGHWAY, Tag.MERGING_LANES},
                  ).write_to_file(str(out), OverwriteExistingFile.ALWAYS)
    return out


def main() -> None:
    print(write(Path(__file__).with_name("ZAM_Merge-1_1_T-1.xml")))


if __name__ == "__main__":
    main()
