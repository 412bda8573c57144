"""Headless rollout videos: MuJoCo's offscreen renderer, planner overlays, mediapy to MP4.

Backends: EGL by default, OSMesa as the fallback (``select_gl_backend`` probes both in a child
process, because MuJoCo fixes its OpenGL backend when it is first imported). The ffmpeg binary
that mediapy needs is the system's, or else the one inside the imageio-ffmpeg package.

One frame per control period, so the video plays in simulated time (20 fps at 50 ms).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

CAMERAS = {"chase": "ego/chase", "top": "ego/top"}
WAYPOINT_RGBA = (0.1, 0.9, 0.2, 0.9)  # green: the planner's target waypoint
FOLLOW_POINT_RGBA = (0.2, 0.5, 1.0, 0.9)  # blue: the safety follow point after a lane change
PATH_RGBA = (1.0, 1.0, 1.0, 0.6)  # the path the lateral controller tracks
COLLISION_RGBA = (1.0, 0.0, 0.0, 0.45)
INVASION_RGBA = (1.0, 0.55, 0.0, 0.45)
EVENT_HOLD = 1.0  # s an event mark stays on screen


class RenderError(RuntimeError):
    """Rendering cannot run here (no OpenGL backend, no ffmpeg, bad size or camera)."""


_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"


def _backend_works(name: str) -> bool:
    env = dict(os.environ, MUJOCO_GL=name)
    if name == "osmesa":
        env["PYOPENGL_PLATFORM"] = "osmesa"
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              timeout=60, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return proc.returncode == 0


def select_gl_backend(user_choice: str | None) -> str:
    """The OpenGL backend to render with; sets MUJOCO_GL. Call before MuJoCo renders."""
    if "mujoco" in sys.modules and not _backend_works(os.environ.get("MUJOCO_GL", "egl")):
        raise RenderError(f"MUJOCO_GL={os.environ.get('MUJOCO_GL')} does not work here")
    candidates = [user_choice] if user_choice else ["egl", "osmesa"]
    for name in candidates:
        if _backend_works(name):
            os.environ["MUJOCO_GL"] = name
            if name == "osmesa":
                os.environ["PYOPENGL_PLATFORM"] = "osmesa"
            return name
    if user_choice:
        raise RenderError(f"MUJOCO_GL={user_choice} cannot create an OpenGL context here")
    raise RenderError("no headless OpenGL backend works: install EGL (Debian: libegl1 "
                      "libgl1-mesa-dri) or OSMesa (Debian: libosmesa6)")


def find_ffmpeg() -> str:
    """An ffmpeg binary for mediapy: the system's, else imageio-ffmpeg's; configures mediapy."""
    import mediapy

    path = shutil.which("ffmpeg")
    if path is None:
        try:
            import imageio_ffmpeg

            path = imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            raise RenderError("no ffmpeg found: pip install imageio-ffmpeg, or install "
                              "Debian's ffmpeg") from None
    mediapy.set_ffmpeg(path)
    return path


class EpisodeRenderer:
    """Renders the env's current state with the planner's waypoints and event marks drawn in."""

    def __init__(self, env, camera: str = "chase", width: int = 640, height: int = 480,
                 label: str = ""):
        import mujoco

        if camera not in CAMERAS:
            raise RenderError(f"unknown camera '{camera}' (choose from {', '.join(CAMERAS)})")
        model = env.physics.model
        max_w, max_h = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
        if not (16 <= width <= max_w and 16 <= height <= max_h):
            raise RenderError(f"frame size {width}x{height} outside 16x16 .. {max_w}x{max_h}")
        self.env = env
        self.camera = CAMERAS[camera]
        self.label = label
        self._mujoco = mujoco
        self.renderer = mujoco.Renderer(model, height, width)
        self._collision_until = -1.0
        self._invasion_until = -1.0

    def close(self) -> None:
        self.renderer.close()

    def _add_geom(self, kind: int, size: Sequence[float], pos: Sequence[float],
                  rgba: Sequence[float]) -> None:
        scene = self.renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return
        self._mujoco.mjv_initGeom(scene.geoms[scene.ngeom], kind,
                                  np.asarray(size, dtype=float), np.asarray(pos, dtype=float),
                                  np.eye(3).reshape(-1), np.asarray(rgba, dtype=np.float32))
        scene.ngeom += 1

    def _markers(self) -> None:
        env, geom = self.env, self._mujoco.mjtGeom
        ego = env.physics.ego()
        sub = env.subtrajectory
        if sub is not None:
            path = sub.path
            x = ego.x + 2.0
            while x < sub.end_x:
                self._add_geom(geom.mjGEOM_SPHERE, (0.12, 0, 0), (x, path.y_at(x), 0.1),
                               PATH_RGBA)
                x += 2.0
            if sub.option == 1:
                self._add_geom(geom.mjGEOM_SPHERE, (0.45, 0, 0),
                               (path.x_end, path.y_end, 0.5), WAYPOINT_RGBA)
                self._add_geom(geom.mjGEOM_SPHERE, (0.45, 0, 0),
                               (sub.end_x, path.y_end, 0.5), FOLLOW_POINT_RGBA)
            else:
                self._add_geom(geom.mjGEOM_SPHERE, (0.45, 0, 0),
                               (sub.end_x, path.y_end, 0.5), WAYPOINT_RGBA)
        t = env.physics.time
        if env.step_events.collision:
            self._collision_until = t + EVENT_HOLD
        if env.step_events.lane_invasion:
            self._invasion_until = t + EVENT_HOLD
        for until, rgba in ((self._collision_until, COLLISION_RGBA),
                            (self._invasion_until, INVASION_RGBA)):
            if t <= until:
                self._add_geom(geom.mjGEOM_BOX, (2.6, 1.2, 1.0), (ego.x, ego.y, 1.0), rgba)

    def _text(self, frame: np.ndarray) -> np.ndarray:
        from PIL import Image, ImageDraw

        from hrl_mujoco.planner import CHOICE_NAMES, OPTION_NAMES

        env = self.env
        ego = env.physics.ego()
        option, choice = env._current
        lines = [f"t {env.physics.time:5.2f} s   v {ego.speed * 3.6:5.1f} km/h",
                 f"{OPTION_NAMES[option]} / {CHOICE_NAMES[option][choice]}"]
        if self.label:
            lines.insert(0, self.label)
        t = env.physics.time
        if t <= self._collision_until:
            lines.append("COLLISION")
        if t <= self._invasion_until:
            lines.append("LANE INVASION")
        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image)
        draw.rectangle((4, 4, 250, 8 + 14 * len(lines)), fill=(0, 0, 0))
        for i, line in enumerate(lines):
            colour = (255, 80, 80) if line in ("COLLISION", "LANE INVASION") else (255, 255, 255)
            draw.text((8, 6 + 14 * i), line, fill=colour)
        return np.asarray(image)

    def frame(self) -> np.ndarray:
        self.renderer.update_scene(self.env.physics.data, camera=self.camera)
        self._markers()
        return self._text(self.renderer.render())


def render_frame(env) -> np.ndarray:
    """``env.render()``: one chase-camera frame (a renderer is kept on the env)."""
    if env._renderer is None:
        env._renderer = EpisodeRenderer(env)
    return env._renderer.frame()


def rollout(env, policy: Callable[[np.ndarray], Any], seed: int,
            renderer: EpisodeRenderer | None) -> dict[str, Any]:
    """One episode with the trace recorded and (if a renderer is given) a frame per period."""
    frames: list[np.ndarray] = []
    env.record_trace = True
    env.control_callback = (lambda e: frames.append(renderer.frame())) if renderer else None
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    if renderer is not None:
        frames.append(renderer.frame())
    trace: list[tuple[float, ...]] = []
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        trace.extend(info["trace"])
        total += reward
        if terminated or truncated:
            break
    env.control_callback = None
    env.record_trace = False
    return {"frames": frames, "trace": trace, "termination": info["termination"],
            "success": info["success"], "total_reward": total, "sim_time": info["sim_time"]}


def side_by_side(videos: Sequence[Sequence[np.ndarray]]) -> list[np.ndarray]:
    """Frames of several videos next to each other; shorter ones hold their last frame."""
    n = max(len(v) for v in videos)
    return [np.concatenate([v[min(k, len(v) - 1)] for v in videos], axis=1) for k in range(n)]


def write_video(path: str | os.PathLike, frames: Sequence[np.ndarray], fps: float) -> None:
    """Writes the MP4 atomically: a temporary file beside it, renamed when complete."""
    import mediapy

    find_ffmpeg()
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        mediapy.write_video(tmp, frames, fps=fps)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
