"""MJCF models of the lane-change scene and the builder that composes them."""

from mjcf_scenes.builder import SceneSpec, TrafficCarSpec, build_mjcf, build_model

__all__ = ["SceneSpec", "TrafficCarSpec", "build_mjcf", "build_model"]
