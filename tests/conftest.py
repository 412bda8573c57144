"""Shared fixtures. The package picks its OpenGL backend itself when something renders; the
tests that render ask for ``backend`` and are skipped where none works.

The suite mirrors the layout: a folder per layer of hrl_mujoco (sim, envs, agent, studies, cli)
and per leaf folder (controllers, eval, mjcf_scenes); the checks across the whole repository
(architecture, packaging, the committed results) sit here. Tests marked ``slow`` (grids,
subprocesses, long trainings, wheels, Ray) are left out by ``python -m pytest -m "not slow"``;
the full run (the README's test command, .ci/run) runs everything.
"""

import importlib.util
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def backend():
    """The OpenGL backend rendering uses here; the test is skipped where there is none."""
    from hrl_mujoco.envs.rendering import RenderError, select_backend

    try:
        return select_backend()
    except RenderError as exc:
        pytest.skip(f"no OpenGL backend on this machine: {exc}")


@pytest.fixture(scope="session")
def benchmark_script():
    """A loader of a script of benchmarks/ by its name (scripts, not a package)."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
