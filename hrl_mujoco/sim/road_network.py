"""A road network scene from plain geometry: lanelet polygons, lane markings, replayed obstacles.

The scene is built from numbers (polylines, footprints, pose tables), never from a file
reader's objects (hrl_mujoco/envs/commonroad/ reads CommonRoad files and hands the geometry
here). The ego car is the lane-change scene's car (mjcf_scenes/ego_car.xml, rebuilt for the
vehicle with ``_apply_car``) on a free joint, its tyres on the ground plane through the same
explicit contact pairs, and its running gear the same ``Chassis``.

- Road: the tyres stay on a flat ground plane; the lanelet surfaces and the markings are visual
  meshes (contype 0): MuJoCo collides a mesh by its convex hull, so a concave road surface
  could not carry the tyres anyway (docs/DESIGN.md 6).
- Obstacles: mocap bodies with a box of the obstacle's footprint, 1.4 m tall. contype 4 and
  conaffinity 2 make a contact with the ego's chassis (contype 2) and none with the ground or
  other obstacles. Their poses are written before every physics step from a table sampled at
  the physics rate (``ObstacleReplay``); an obstacle outside its recorded time is parked 50 m
  under the ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hrl_mujoco.mjcf_scenes.builder import (
    EGO_CAR_XML,
    ROAD_XML,
    TYRE_CONTACT,
    WHEELS,
    EgoCarSpec,
    _apply_car,
    mjcf,
)
from hrl_mujoco.sim.chassis import Chassis
from hrl_mujoco.sim.physics import EgoState, pose_ego, read_ego
from hrl_mujoco.sim.vehicle import DEFAULT, VehicleParams

MARKING_WIDTH = 0.15  # m
DASH_LENGTH = 3.0  # m paint, then as much gap
SURFACE_Z = 0.002  # m, the asphalt meshes above the ground plane
MARKING_Z = 0.004  # m
OBSTACLE_HEIGHT = 0.7  # m, half height of an obstacle's box, centred 0.7 m above the road
PARKED_Z = -50.0  # m, where an obstacle waits outside its recorded time
# m, the model's statistic extent: MuJoCo scales the cameras' near and far clipping planes by
# it (znear 0.01 of it), and the extent it would compute from a scenario's ground plane (920 m
# on FRA_Anglet-1_1, 7061 m on DEU_A9-3_1) cut away the road in front of the chase camera.
VIEW_EXTENT = 100.0
_OBSTACLE_RGBA = (0.9, 0.75, 0.1, 1.0)
_STATIC_RGBA = (0.15, 0.35, 0.85, 1.0)


@dataclass(frozen=True)
class LaneletGeometry:
    """One lanelet: its left and right bounds (N x 2 arrays, m, the same N) and the marking of
    each bound ('solid', 'dashed' or 'none')."""

    left: np.ndarray
    right: np.ndarray
    left_marking: str = "none"
    right_marking: str = "none"


@dataclass(frozen=True)
class ObstacleGeometry:
    """A rectangle footprint [m] (length along its heading, width across)."""

    name: str
    length: float
    width: float
    static: bool = False


@dataclass(frozen=True)
class NetworkSceneSpec:
    lanelets: tuple[LaneletGeometry, ...]
    obstacles: tuple[ObstacleGeometry, ...] = ()
    timestep: float = 0.005  # s
    ego: EgoCarSpec = field(default_factory=EgoCarSpec)


def _strip(points: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right edges of a band of ``half_width`` around a polyline (N x 2)."""
    d = np.gradient(points, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    n[n == 0.0] = 1.0
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / n
    return points + half_width * normal, points - half_width * normal


def _dashes(points: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """The painted pieces of a dashed line, DASH_LENGTH on and DASH_LENGTH off along the arc,
    each a straight quad: (D x 2 x 2 left edges, D x 2 x 2 right edges) of its two ends."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    starts = np.arange(0.0, s[-1], 2.0 * DASH_LENGTH)
    ends = np.minimum(starts + DASH_LENGTH, s[-1])
    keep = ends - starts > 1e-3
    starts, ends = starts[keep], ends[keep]
    a = np.stack([np.interp(starts, s, points[:, 0]), np.interp(starts, s, points[:, 1])], 1)
    b = np.stack([np.interp(ends, s, points[:, 0]), np.interp(ends, s, points[:, 1])], 1)
    d = b - a
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    normal = half_width * np.stack([-d[:, 1], d[:, 0]], axis=1)
    ends_xy = np.stack([a, b], axis=1)  # D x 2 x 2
    return ends_xy + normal[:, None, :], ends_xy - normal[:, None, :]


def _stl(triangles: np.ndarray) -> bytes:
    """Binary STL of T x 3 x 3 triangle corners (normals left 0: MuJoCo computes its own)."""
    record = np.zeros(len(triangles), dtype=[("normal", "<f4", 3), ("corners", "<f4", (3, 3)),
                                             ("attr", "<u2")])
    record["corners"] = triangles
    return b"\0" * 80 + np.uint32(len(triangles)).tobytes() + record.tobytes()


class _MeshBuffer:
    """Vertices and faces of one flat mesh made of quad strips."""

    def __init__(self, z: float):
        self.z = z
        self.vertices: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.count = 0

    def add_band(self, left: np.ndarray, right: np.ndarray) -> None:
        n = len(left)
        if n < 2:
            return
        v = np.empty((2 * n, 3))
        v[0::2, :2], v[1::2, :2], v[:, 2] = left, right, self.z
        k = np.arange(n - 1) * 2 + self.count
        # Two triangles per quad, counter-clockwise seen from above for a left-to-right band.
        tri = np.concatenate([np.stack([k, k + 1, k + 2], 1), np.stack([k + 1, k + 3, k + 2], 1)])
        self.vertices.append(v)
        self.faces.append(tri)
        self.count += 2 * n

    def add_quads(self, left: np.ndarray, right: np.ndarray) -> None:
        """Separate quads: ``left`` and ``right`` are Q x 2 x 2 (each quad's two ends)."""
        q = len(left)
        if q == 0:
            return
        v = np.empty((q, 4, 3))
        v[:, 0, :2], v[:, 1, :2] = left[:, 0], right[:, 0]
        v[:, 2, :2], v[:, 3, :2] = left[:, 1], right[:, 1]
        v[..., 2] = self.z
        k = (np.arange(q) * 4 + self.count)[:, None]
        tri = np.concatenate([k + [0, 1, 2], k + [1, 3, 2]])
        self.vertices.append(v.reshape(-1, 3))
        self.faces.append(tri)
        self.count += 4 * q

    def add_to(self, root: mjcf.RootElement, name: str, material: str) -> None:
        if not self.vertices:
            return
        vertex = np.concatenate(self.vertices)
        faces = np.concatenate(self.faces)
        # Both windings, so the surface shows from above whichever way a band runs.
        faces = np.concatenate([faces, faces[:, ::-1]])
        # A binary STL asset: writing thousands of numbers into the XML text is slow.
        root.asset.add("mesh", name=name, file=mjcf.Asset(_stl(vertex[faces]), ".stl"),
                       inertia="shell")
        root.worldbody.add("geom", name=name, type="mesh", mesh=name, material=material,
                           contype=0, conaffinity=0, group=1, density=0)


def build_network_mjcf(spec: NetworkSceneSpec) -> mjcf.RootElement:
    """The scene as an MJCF tree: ground, road meshes, ego car, one mocap body per obstacle."""
    root = mjcf.from_path(str(ROAD_XML))
    root.option.timestep = spec.timestep
    points = np.concatenate([np.concatenate([ll.left, ll.right]) for ll in spec.lanelets])
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo) + 50.0
    ground = root.find("geom", "ground")
    ground.size = [float(half[0]), float(half[1]), 0.1]
    ground.pos = [float(centre[0]), float(centre[1]), 0.0]
    surface, paint = _MeshBuffer(SURFACE_Z), _MeshBuffer(MARKING_Z)
    for ll in spec.lanelets:
        surface.add_band(ll.left, ll.right)
        for bound, marking in ((ll.left, ll.left_marking), (ll.right, ll.right_marking)):
            if marking == "solid":
                paint.add_band(*_strip(bound, 0.5 * MARKING_WIDTH))
            elif marking == "dashed":
                paint.add_quads(*_dashes(bound, 0.5 * MARKING_WIDTH))
    surface.add_to(root, "road_surface", "asphalt")
    paint.add_to(root, "road_markings", "marking")

    ego = mjcf.from_path(str(EGO_CAR_XML))
    if spec.ego != EgoCarSpec():
        _apply_car(ego, spec.ego)
    # The chase camera turns with the car (ego_car.xml's keeps the world's x axis, the
    # straight road's), so it stays behind the ego on a curved road.
    ego.find("camera", "chase").mode = "fixed"
    frame = root.worldbody.attach(ego)
    frame.add("freejoint", name="ego_root")
    ground_geom = root.find("geom", "ground")
    for w in WHEELS:
        root.contact.add("pair", name=f"tyre_{w}", geom1=ground_geom,
                         geom2=ego.find("geom", f"{w}_tyre"), **TYRE_CONTACT)
    for k, ob in enumerate(spec.obstacles):
        body = root.worldbody.add("body", name=f"obstacle_{k}", mocap=True,
                                  pos=[0.0, 0.0, PARKED_Z])
        rgba = _STATIC_RGBA if ob.static else _OBSTACLE_RGBA
        body.add("geom", name=f"obstacle_{k}_box", type="box",
                 size=[0.5 * ob.length, 0.5 * ob.width, OBSTACLE_HEIGHT],
                 pos=[0.0, 0.0, OBSTACLE_HEIGHT], rgba=list(rgba), contype=4, conaffinity=2,
                 condim=3, friction=[0.6, 0.005, 0.0001])
    root.statistic.extent = VIEW_EXTENT
    root.visual.map.zfar = max(50.0, 3.0 * float(max(half)) / VIEW_EXTENT)
    root.worldbody.add("camera", name="overview",
                       pos=[float(centre[0]), float(centre[1]), float(1.2 * max(half))],
                       xyaxes=[1, 0, 0, 0, 1, 0], fovy=60)
    return root


@dataclass
class ObstacleReplay:
    """Poses of every obstacle at every physics step: x, y, yaw [m, rad] of shape
    (steps, obstacles), and whether each obstacle exists then."""

    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    present: np.ndarray

    def __post_init__(self):
        # Rows of MuJoCo's mocap_pos and mocap_quat per step, written whole in the step loop.
        half = 0.5 * self.yaw
        self.pos = np.stack([self.x, self.y, np.where(self.present, 0.0, PARKED_Z)], axis=2)
        self.quat = np.stack([np.cos(half), np.zeros_like(half), np.zeros_like(half),
                              np.sin(half)], axis=2)
        self.steps = self.x.shape[0]


def sample_trajectory(times: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
                      at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A recorded trajectory (states at ``times`` [s]) at the times ``at``: positions and
    headings interpolated linearly (headings unwrapped first); outside the recorded span the
    obstacle is absent."""
    if len(times) == 1:
        ok = np.isclose(at, times[0]) | (at >= times[0])
        ok &= at <= times[0] + 1e-9
        return (np.full_like(at, x[0]), np.full_like(at, y[0]), np.full_like(at, yaw[0]), ok)
    yaw_u = np.unwrap(yaw)
    present = (at >= times[0] - 1e-9) & (at <= times[-1] + 1e-9)
    return (np.interp(at, times, x), np.interp(at, times, y), np.interp(at, times, yaw_u),
            present)


class NetworkPhysics:
    """MjModel + MjData of a road network scene, read and written by name; the ego's state is
    in the scene's (the file's) coordinates."""

    def __init__(self, spec: NetworkSceneSpec, vehicle: VehicleParams = DEFAULT,
                 control_period: float = 0.05):
        self.vehicle = vehicle
        self.spec = spec
        root = build_network_mjcf(spec)
        self.model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
        self.data = mujoco.MjData(self.model)
        m = self.model
        joint = m.joint("ego/ego_root/")
        self._ego_qpos = int(joint.qposadr[0])
        self._ego_qvel = int(joint.dofadr[0])
        self._ego_root = int(m.body("ego/").id)
        self._ego_geoms = frozenset(
            g for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == self._ego_root)
        self._obstacle_geoms = {int(m.geom(f"obstacle_{k}_box").id): k
                                for k in range(len(spec.obstacles))}
        self._mocap = [int(m.body_mocapid[m.body(f"obstacle_{k}").id])
                       for k in range(len(spec.obstacles))]
        if self._mocap != list(range(m.nmocap)):  # the replay writes mocap rows in this order
            raise RuntimeError("the obstacles' mocap bodies are not numbered in order")
        self._tyre_geoms = [int(m.geom(f"ego/{w}_tyre").id) for w in WHEELS]
        self._tyre_pairs = [int(m.pair(f"tyre_{w}").id) for w in WHEELS]
        self._spin_dofs = [int(m.joint(f"ego/{w}_spin").dofadr[0]) for w in WHEELS]
        self._ground_contacts, self._step_contact = len(self._spin_dofs), None
        self._contact_state: tuple[EgoState, int] | None = None
        self._steer_qpos = [int(m.joint(f"ego/{w}_steer").qposadr[0]) for w in WHEELS[:2]]
        self.wheel_radius = float(m.geom_size[self._tyre_geoms[2], 0])
        self.ego_half_extents = tuple(float(v) for v in m.geom("ego/chassis_body").size[:2])
        front = m.body("ego/front_left_knuckle").pos[0]
        rear = m.body("ego/rear_left_knuckle").pos[0]
        self.wheelbase = float(front - rear)
        self._ground = int(m.geom("ground").id)
        self._fault_warnings = np.array([
            mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
            mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_CONTACTFULL,
            mujoco.mjtWarning.mjWARN_CNSTRFULL], dtype=int)
        self._fault_list = self._fault_warnings.tolist()
        self.chassis = Chassis(m, self.data, vehicle, control_period)
        self._controls = (0.0, 0.0, 0.0)
        self.replay: ObstacleReplay | None = None
        self._step_index = 0
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        # Views of MjData's arrays (their memory stays for the model's life): the attribute
        # lookups make a new array object on every access.
        self._mocap_pos = self.data.mocap_pos
        self._mocap_quat = self.data.mocap_quat
        self._warnings = self.data.warning.number

    # --- conditions and episode set-up ------------------------------------------------------
    def set_conditions(self, tyre_friction: float, ego_mass_scale: float = 1.0) -> None:
        """Road-tyre friction (ego_mass_scale 1 only: the network scene keeps the model's mass)."""
        if ego_mass_scale != 1.0:
            raise ValueError("ego_mass_scale must be 1 on a road network scene")
        m = self.model
        for g in (self._ground, *self._tyre_geoms):
            m.geom_friction[g, 0] = tyre_friction
        for p in self._tyre_pairs:
            m.pair_friction[p, :2] = tyre_friction
        self.chassis.set_road(tyre_friction)

    def reset(self, x: float, y: float, yaw: float, speed: float, yaw_rate: float,
              replay: ObstacleReplay) -> None:
        """The ego at (x, y) [m] heading ``yaw`` [rad] at ``speed`` [m/s] and ``yaw_rate``
        [rad/s], the obstacles at their first replayed poses, time 0."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q, v = self._ego_qpos, self._ego_qvel
        d.qpos[q:q + 3] = (x, y, 0.0)
        d.qpos[q + 3:q + 7] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))
        d.qvel[v:v + 3] = (speed * math.cos(yaw), speed * math.sin(yaw), 0.0)
        d.qvel[v + 5] = yaw_rate
        for dof in self._spin_dofs:
            d.qvel[dof] = speed / self.wheel_radius
        self.replay = replay
        self._step_index = 0
        self._write_obstacles(0)
        self._controls = (0.0, 0.0, 0.0)
        self.chassis.reset()
        mujoco.mj_forward(m, d)
        # The tyres' contacts with the ground at the start (obstacle contacts come on top).
        self._ground_contacts = len(self._spin_dofs)
        self._step_contact, self._contact_state = None, None

    def _write_obstacles(self, k: int) -> None:
        r = self.replay
        if r is None or not self._mocap:
            return
        k = min(k, r.steps - 1)
        self._mocap_pos[:] = r.pos[k]
        self._mocap_quat[:] = r.quat[k]

    # --- commands and stepping --------------------------------------------------------------
    def set_ego_controls(self, steer: float, throttle: float, brake: float) -> None:
        self._controls = (steer, throttle, brake)

    def step(self, nstep: int, observe: Callable[[], None] | None = None) -> None:
        """``nstep`` physics steps; before each, the obstacles' poses of that step's end."""
        self.chassis.update(*self._controls)
        per_step = self.chassis.per_step_now
        r, model, data, step = self.replay, self.model, self.data, mujoco.mj_step
        # A contact with an obstacle may begin and end between two control periods (the ego
        # bounces off): the first one seen after any physics step is kept. More contacts than
        # the tyres' alone is the cheap sign to look for one.
        self._step_contact, self._contact_state = None, None
        ground = self._ground_contacts
        if r is None or not self._mocap:
            for _ in range(nstep):
                self._step_index += 1
                if per_step:
                    self.chassis.step_update()
                step(model, data)
                if observe is not None:
                    observe()
            return
        # _write_obstacles inlined: the same rows written, a function call less per step.
        pos, quat, last = r.pos, r.quat, r.steps - 1
        mocap_pos, mocap_quat = self._mocap_pos, self._mocap_quat
        for _ in range(nstep):
            self._step_index += 1
            k = min(self._step_index, last)
            mocap_pos[:] = pos[k]
            mocap_quat[:] = quat[k]
            if per_step:
                self.chassis.step_update()
            step(model, data)
            if data.ncon > ground and self._step_contact is None:
                self._step_contact = self.ego_obstacle_contact()
                if self._step_contact is not None:  # the state of the first touch
                    self._contact_state = (self.ego(), self._step_index)
            if observe is not None:
                observe()

    # --- reading ----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def step_index(self) -> int:
        return self._step_index

    def ego(self) -> EgoState:
        return read_ego(self.model, self.data, self._ego_qpos, self._ego_qvel, self._ego_root)

    def ego_height(self) -> float:
        return float(self._qpos[self._ego_qpos + 2])

    def steer_angle(self) -> float:
        return 0.5 * float(self._qpos[self._steer_qpos[0]] + self._qpos[self._steer_qpos[1]])

    def obstacle_pose(self, k: int) -> tuple[float, float, float]:
        """x, y [m] and yaw [rad] of obstacle ``k``'s body in the MuJoCo state."""
        body = self.model.body(f"obstacle_{k}").id
        x, y, _ = self.data.xpos[body]
        w, _, _, z = self.data.xquat[body]
        return float(x), float(y), 2.0 * math.atan2(float(z), float(w))

    def obstacle_contact_in_step(self) -> int | None:
        """The obstacle the ego touched first during the last ``step`` call (after any of its
        physics steps, though the contact may have ended since), else the one it touches now,
        else None."""
        if self._step_contact is not None:
            return self._step_contact
        return self.ego_obstacle_contact()

    def contact_state(self) -> tuple[EgoState, int] | None:
        """The ego and the physics step index at the first touch of the last ``step`` call's
        contact (obstacle_contact_in_step), None where it touched nothing during the call (a
        contact found only now is at the present state)."""
        return self._contact_state

    def ego_obstacle_contact(self) -> int | None:
        """The index of an obstacle the ego touches (a MuJoCo contact), else None."""
        d = self.data
        if d.ncon == 0:
            return None
        ego, obstacles = self._ego_geoms, self._obstacle_geoms
        for g1, g2 in d.contact.geom[:d.ncon].tolist():
            if g1 in ego and g2 in obstacles:
                return obstacles[g2]
            if g2 in ego and g1 in obstacles:
                return obstacles[g1]
        return None

    def diverged(self) -> bool:
        number = self._warnings.tolist()
        return any(number[w] for w in self._fault_list)

    def show_state(self, x: float, y: float, yaw: float, steer: float, spin_angle: float,
                   replay: ObstacleReplay | None, step_index: int, time: float) -> None:
        """Poses only, for drawing a state that another model computed
        (hrl_mujoco/sim/network_reduced.py): the ego at (x, y, yaw) at its reset height, the
        front wheels at ``steer`` [rad], every wheel turned by ``spin_angle`` [rad], the
        obstacles at the replay's row ``step_index``."""
        m, d = self.model, self.data
        pose_ego(m, d, self._ego_qpos, self._steer_qpos, x, y, yaw, steer, spin_angle)
        self.replay = replay
        self._write_obstacles(step_index)
        d.time = time
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)  # the cameras attached to the car follow it

    def sync_scene(self) -> None:
        """Nothing to do: the MuJoCo state is the scene that rendering draws."""
