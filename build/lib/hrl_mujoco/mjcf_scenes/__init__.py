"""MJCF models of the lane-change scene and the builder that composes them.

Importing this package creates no OpenGL context and loads no GL library (see builder.py).
"""

from .builder import (
    WHEELS,
    EgoCarSpec,
    SceneSpec,
    TrafficCarSpec,
    build_mjcf,
    build_model,
    traffic_footprint,
)

__all__ = ["WHEELS", "EgoCarSpec", "SceneSpec", "TrafficCarSpec", "build_mjcf", "build_model",
           "traffic_footprint"]
