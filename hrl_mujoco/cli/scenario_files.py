"""``--scenario`` naming CommonRoad scenario files (a .xml or .xml.gz file, a folder of them, or
a comma-separated list) rather than a preset or a fields file."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from hrl_mujoco.envs.commonroad.names import is_scenario_name
from hrl_mujoco.envs.config import ScenarioConfig


def is_scenario_file(spec: str) -> bool:
    """Whether ``spec`` names scenario files: .xml or .xml.gz files or folders, comma-separated."""
    parts = [p for p in spec.split(",") if p]
    return bool(parts) and all(is_scenario_name(p) or Path(p).is_dir() for p in parts)


def scenario_paths(spec: str) -> list[str]:
    return [p for p in spec.split(",") if p]


def file_config(a: Any) -> ScenarioConfig:
    """The testbed's fields for a scenario file's episodes: the flags and --set values on the
    default preset (the file gives the road, the traffic and the task)."""
    return ScenarioConfig.from_overrides(**dataclasses.replace(a, scenario="paper")
                                         .scenario_overrides())
