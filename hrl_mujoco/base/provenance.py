"""What a run records of how it was made: the versions of the libraries that decide its numbers,
and the ``provenance`` record every result file the command line writes carries.

A run reproduces to the bit only with the same versions (constraints.txt: with MuJoCo 4.1.0 the
figures move after their eighth significant digit, a single episode's return after its
ninth), so a training run's
config.json keeps them and a resume on other versions says so.

``provenance()`` gives the command line, the code version (``git describe`` of the checkout the
package runs from, else the package version), the library versions, the machine, the wall
seconds since the command started and the CPU seconds spent since (user and system, of the
process and of the worker processes it has waited for: on a shared machine the wall time
counts other processes' share too), whether it continued earlier work, and the scenario flags
it ran with (preset, file, every --set value). The machine's entry holds its vector
instruction set, the torch kernel setting in force (hrl_mujoco/base/kernels.py: training curves
follow it) and its 1-minute load
average when the command started and when the record was made (other processes' share of the
cores, which timings depend on). The command line calls ``begin`` once; a
library caller that does not gets the interpreter's own argv and the time of import.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from hrl_mujoco.base.kernels import kernel_setting

# The physics, the controllers' numerics (numpy, scipy through python-control, DAQP) and the
# networks (torch); dm-control builds the scene's MJCF.
LIBRARIES = ("hrl-mujoco", "mujoco", "dm-control", "numpy", "scipy", "control", "daqp", "torch")
# What a result file names beside them: the environment API.
RECORDED = (*LIBRARIES, "gymnasium")


def _load() -> float | None:
    """The 1-minute load average (None where the platform has none)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def _cpu() -> float:
    """User and system CPU seconds of this process and of its waited-for children."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


_run: dict[str, Any] = {"command": None, "scenario": None, "start": time.perf_counter(),
                        "cpu": _cpu(), "load": _load()}


def library_versions(names: tuple[str, ...] = LIBRARIES) -> dict[str, str]:
    """{name: installed version} of LIBRARIES ('absent' where not installed) and 'python'.
    torch, once imported, by its own ``__version__``: PyPI's CUDA wheel is '2.13.0' to the
    package metadata but '2.13.0+cu130' to torch, and the build is part of what ran."""
    found = {}
    for name in names:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "absent"
    if "torch" in sys.modules:
        found["torch"] = str(sys.modules["torch"].__version__)
    return {**found, "python": platform.python_version()}


def versions_moved(recorded: dict[str, str]) -> list[str]:
    """'name recorded (now installed)' for each recorded version that is not installed now."""
    now = library_versions()
    return [f"{name} {was} (now {now[name]})" for name, was in recorded.items()
            if name in now and now[name] != was]


def begin(command: str, scenario: dict[str, Any] | None = None) -> None:
    """The command under way (its line, the scenario its flags set), its start time and the
    load then, and the code version as the checkout is at the start."""
    _run.update(command=command, scenario=scenario, start=time.perf_counter(), cpu=_cpu(),
                load=_load())
    code_version()


# What a result is made by: the checkout but its result files and prose. A command that writes
# a committed result file (an evaluation JSON, a report) leaves the checkout modified, and the
# next command of the same study still runs the committed code.
NOT_CODE = (":(exclude)results", ":(exclude)benchmarks/results", ":(exclude)*.md")


@cache
def code_version() -> str:
    """``git describe --always`` of the checkout holding the package, with ``-dirty`` where a
    tracked file other than result files and markdown (NOT_CODE) differs from the commit;
    outside a git checkout (an installed wheel), the package version."""
    here = Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(["git", "-C", str(here), "describe", "--always", "--abbrev=12"],
                              capture_output=True, text=True, timeout=10, check=False)
        if done.returncode == 0 and done.stdout.strip() and (here / ".git").exists():
            changed = subprocess.run(["git", "-C", str(here), "diff", "--quiet", "HEAD", "--",
                                      ".", *NOT_CODE], capture_output=True, timeout=10,
                                     check=False)
            return "git " + done.stdout.strip() + ("-dirty" if changed.returncode else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        return version("hrl-mujoco")
    except PackageNotFoundError:
        return "unknown"


@cache
def simd_level() -> str:
    """The widest vector instruction set numpy finds on this CPU ("AVX512_SKX", "AVX2", ...).
    torch, numpy and OpenBLAS choose their code by it, and a training curve or the MPC's last
    digits differ between machines that differ in it (docs/reproducibility.md)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:
        try:  # numpy 1.x
            from numpy.core._multiarray_umath import __cpu_features__ as features
        except ImportError:
            return "unknown"
    for name in ("AVX512_SKX", "AVX512F", "AVX2", "AVX", "SSE42", "ASIMD", "VSX"):
        if features.get(name):
            return name
    return "none found"


def provenance(resumed: bool | None = None,
               scenario: dict[str, Any] | None = None) -> dict[str, Any]:
    """The record a result file keeps of what made it (module docstring). ``resumed``: it
    continued or kept earlier work (None where that does not apply); ``scenario``: the
    scenario flags, where the caller knows them better than the command line's record."""
    command = _run["command"]
    if command is None:
        command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else ""
    return {"command": command, "code_version": code_version(),
            "libraries": library_versions(RECORDED),
            "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                        "simd": simd_level(), "kernels": kernel_setting(),
                        "load_average_1min": {"start": _run["load"], "end": _load()}},
            "wall_seconds": round(time.perf_counter() - _run["start"], 3),
            "cpu_seconds": round(_cpu() - _run["cpu"], 3),
            "resumed": resumed,
            "scenario": scenario if scenario is not None else _run["scenario"]}
