"""Composes the lane-change scene from the model files with dm_control.mjcf.

The builder takes plain numbers (lengths, lane count, positions) and knows nothing of the
environment or the agent. Every element of the result is named: the ego car's elements are
prefixed ``ego/``, traffic cars ``<name>/`` (for example ``obstacle/chassis``, ``car_a/drive``).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
import sys
from pathlib import Path

import mujoco  # first: mujoco reads the user's MUJOCO_GL for its own GL contexts


def _import_mjcf_without_renderer():
    """``dm_control.mjcf``, imported with dm_control's renderer switched off.

    dm_control picks an OpenGL backend when it is first imported; with ``MUJOCO_GL=egl`` (or
    none set, after GLFW fails on a headless machine) it initialises an EGL display right then,
    which loads the GL driver (Mesa and its LLVM) into the process. That driver must not be in
    a process that later loads torch's triton (the crash of issue 10). This package only
    composes MJCF with dm_control and renders with MuJoCo's own contexts
    (hrl_mujoco/rendering.py), so dm_control's renderer is never needed.
    """
    if "dm_control._render" in sys.modules:  # the caller's process chose already: theirs
        from dm_control import mjcf
        return mjcf
    saved = os.environ.get("MUJOCO_GL")
    os.environ["MUJOCO_GL"] = "disable"
    try:
        from dm_control import mjcf
    finally:
        if saved is None:
            del os.environ["MUJOCO_GL"]
        else:
            os.environ["MUJOCO_GL"] = saved
    return mjcf


mjcf = _import_mjcf_without_renderer()

MODEL_DIR = Path(__file__).resolve().parent
EGO_CAR_XML = MODEL_DIR / "ego_car.xml"
TRAFFIC_CAR_XML = MODEL_DIR / "traffic_car.xml"
ROAD_XML = MODEL_DIR / "road.xml"

# Body colours of the scripted cars, so a video tells them apart.
_OBSTACLE_RGBA = (0.15, 0.35, 0.85, 1.0)
_TRAFFIC_RGBA = (0.9, 0.75, 0.1, 1.0)

MARKING_WIDTH = 0.15  # m, a common lane-line width
DASH_LENGTH = 3.0  # m, dashed lane divider: 3 m paint, 3 m gap


@dataclasses.dataclass(frozen=True)
class TrafficCarSpec:
    """A scripted car placed at ``(x, lane)`` at the start; ``x`` is its slide-joint origin."""

    name: str
    lane: int
    parked: bool = False


@dataclasses.dataclass(frozen=True)
class SceneSpec:
    """Plain parameters of the scene geometry (units in the field names' comments)."""

    road_length: float = 160.0  # m, from road_start forwards
    road_start: float = -30.0  # m, x of the road's rear end
    lane_width: float = 3.5  # m
    num_lanes: int = 2
    timestep: float = 0.005  # s, physics step
    traffic: tuple[TrafficCarSpec, ...] = (
        TrafficCarSpec("obstacle", lane=0, parked=True),
        TrafficCarSpec("car_a", lane=1),
        TrafficCarSpec("car_b", lane=1),
    )

    def lane_center(self, lane: int) -> float:
        """y of a lane's centre line [m]; lane 0 is the ego lane, lanes count to the left (+y)."""
        return lane * self.lane_width

    @property
    def road_right_edge(self) -> float:
        return -0.5 * self.lane_width

    @property
    def road_left_edge(self) -> float:
        return (self.num_lanes - 0.5) * self.lane_width


def _add_markings(root: mjcf.RootElement, spec: SceneSpec) -> None:
    """Asphalt strip, solid edge lines and dashed lane dividers: visual only (no collisions)."""
    wb = root.worldbody
    half_len = 0.5 * spec.road_length
    x_mid = spec.road_start + half_len
    y_mid = 0.5 * (spec.road_left_edge + spec.road_right_edge)
    half_width = 0.5 * spec.num_lanes * spec.lane_width
    visual = {"contype": 0, "conaffinity": 0, "group": 1}
    wb.add("geom", name="asphalt", type="box", size=[half_len, half_width, 0.001],
           pos=[x_mid, y_mid, 0.001], material="asphalt", **visual)
    for side, y in (("right", spec.road_right_edge), ("left", spec.road_left_edge)):
        wb.add("geom", name=f"edge_line_{side}", type="box",
               size=[half_len, 0.5 * MARKING_WIDTH, 0.001], pos=[x_mid, y, 0.003],
               material="marking", **visual)
    for lane in range(spec.num_lanes - 1):
        y = spec.lane_center(lane) + 0.5 * spec.lane_width
        # One checker period (white + asphalt cell) per 2 * DASH_LENGTH of road; half a period
        # across, so a single row of cells shows: dashes and gaps of DASH_LENGTH.
        root.asset.add("material", name=f"lane_line_{lane}_paint", texture="dashes",
                       texrepeat=[spec.road_length / (2.0 * DASH_LENGTH), 0.5])
        wb.add("geom", name=f"lane_line_{lane}", type="box",
               size=[half_len, 0.5 * MARKING_WIDTH, 0.001], pos=[x_mid, y, 0.003],
               material=f"lane_line_{lane}_paint", **visual)


@functools.cache
def footprint(car: str) -> tuple[float, float]:
    """(half length, half width) [m] of a car model's chassis box, ``car`` 'ego' or 'traffic':
    the footprint that collision gaps, car following and the slot rule reason about."""
    files = {"ego": (EGO_CAR_XML, "chassis_body"), "traffic": (TRAFFIC_CAR_XML, "chassis")}
    path, geom = files[car]
    size = mjcf.from_path(str(path)).find("geom", geom).size
    return float(size[0]), float(size[1])


def build_mjcf(spec: SceneSpec = SceneSpec()) -> mjcf.RootElement:
    """The scene as an MJCF tree: road, ego car on a free joint, traffic cars on slide joints."""
    if spec.timestep <= 0:
        raise ValueError(f"timestep must be > 0 s, got {spec.timestep}")
    root = mjcf.from_path(str(ROAD_XML))
    root.option.timestep = spec.timestep
    ground = root.find("geom", "ground")
    ground.size = [spec.road_length, 80.0, 0.1]  # m; wide enough to fill the top camera
    ground.pos = [spec.road_start + 0.5 * spec.road_length, 0, 0]
    _add_markings(root, spec)

    ego = mjcf.from_path(str(EGO_CAR_XML))
    frame = root.worldbody.attach(ego)
    frame.add("freejoint", name="ego_root")

    traffic_template = mjcf.from_path(str(TRAFFIC_CAR_XML))
    for car in spec.traffic:
        model = copy.deepcopy(traffic_template)  # one RootElement cannot be attached twice
        model.model = car.name
        body_rgba = _OBSTACLE_RGBA if car.parked else _TRAFFIC_RGBA
        model.find("geom", "chassis").rgba = body_rgba
        model.find("geom", "cabin").rgba = [min(1.0, 1.15 * c) for c in body_rgba[:3]] + [1.0]
        root.worldbody.attach(model).pos = [0.0, spec.lane_center(car.lane), 0.0]

    x_mid = spec.road_start + 0.5 * spec.road_length
    y_mid = 0.5 * (spec.road_left_edge + spec.road_right_edge)
    root.worldbody.add("camera", name="overview", pos=[x_mid, y_mid, 0.6 * spec.road_length],
                       xyaxes=[1, 0, 0, 0, 1, 0], fovy=60)
    return root


def build_model(spec: SceneSpec = SceneSpec()) -> mujoco.MjModel:
    """Compiles the scene to an MjModel (assets come from the model files themselves)."""
    root = build_mjcf(spec)
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
