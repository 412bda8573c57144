"""MJCF models of the lane-change scene and the builder that composes them."""

import os

# dm_control picks an OpenGL backend on import; without this it tries GLFW, which warns on a
# machine with no display. EGL renders headless; a user's own MUJOCO_GL wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from mjcf_scenes.builder import SceneSpec, TrafficCarSpec, build_mjcf, build_model

__all__ = ["SceneSpec", "TrafficCarSpec", "build_mjcf", "build_model"]
