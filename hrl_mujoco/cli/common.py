"""What several verbs share: the positive-count check, the scenario their flags describe, and
JSON on stdout."""

from __future__ import annotations

from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import json_text
from hrl_mujoco.cli.arguments import NoiseArgs
from hrl_mujoco.envs.config import ScenarioConfig


def check_positive(name: str, value: int) -> None:
    if value <= 0:
        raise UserError(f"--{name.replace('_', '-')} must be > 0, got {value}")


def scenario_fields(a: Any) -> dict[str, Any]:
    """The scenario fields the verb's flags set (vehicle, gains, noise), for the studies that
    record them and build each cell's config."""
    overrides = a.scenario_overrides()
    if isinstance(a, NoiseArgs):
        overrides["noise_std"] = a.noise_level()
    return overrides


def scenario_config(a: Any) -> ScenarioConfig:
    """The scenario the verb's flags describe, built once."""
    return ScenarioConfig.from_overrides(**scenario_fields(a))


def print_json(data: Any) -> None:
    print(json_text(data), end="")
