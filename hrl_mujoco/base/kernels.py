"""One seed, one training curve on every x86-64 machine with AVX2: torch's oneDNN kernels held
to AVX2.

torch runs its LSTM layers (and the memory reorders around them) through oneDNN, which picks its
code by the widest instruction set of the CPU. On an AVX-512 machine those kernels round
differently from an AVX2 machine's, and a training run parts from the same seed's run on AVX2
after a few hundred episodes. ``ONEDNN_MAX_CPU_ISA=AVX2`` caps oneDNN at AVX2: with it an
AVX-512 machine trains the committed Table I cell (made on an AVX2 machine) byte for byte, all
2000 episodes (docs/reproducibility.md). torch's own ATen kernels
(``ATEN_CPU_CAPABILITY=avx2``) are not what parts the curves and are left alone.

``pin_kernels`` sets the cap in this process's environment, where the user has not set
``ONEDNN_MAX_CPU_ISA`` already, unless ``HRL_MUJOCO_NATIVE_KERNELS=1`` asks for the machine's own
fastest kernels. oneDNN reads the variable when it creates its first primitive, so the cap holds
when it is set before the first torch operation that reaches oneDNN, even after ``import
torch``; ``import hrl_mujoco`` calls ``pin_kernels``, so the command line, the worker processes
it spawns (they inherit the environment) and a library user who imports hrl_mujoco before running
torch all get it. Only x86-64 CPUs with AVX2 are capped: on others AVX2 names no instruction set the CPU has.
"""

from __future__ import annotations

import os
import platform
from typing import Any

NATIVE_FLAG = "HRL_MUJOCO_NATIVE_KERNELS"
ISA_VARIABLE = "ONEDNN_MAX_CPU_ISA"
PINNED_ISA = "AVX2"
X86_64 = ("x86_64", "amd64")

# What pin_kernels decided in this process: "pinned", "native" (asked for), "user" (the user's
# own ONEDNN_MAX_CPU_ISA) or "not x86-64 with AVX2".
_decision: dict[str, str] = {}


def _has_avx2() -> bool:
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:
        try:  # numpy 1.x
            from numpy.core._multiarray_umath import __cpu_features__ as features
        except ImportError:
            return False
    return bool(features.get("AVX2"))


def pin_kernels() -> str:
    """Cap oneDNN at AVX2 in this process's environment (module docstring) and say what holds:
    'pinned', 'user' (ONEDNN_MAX_CPU_ISA was set already, to another value), 'native'
    (HRL_MUJOCO_NATIVE_KERNELS=1) or 'not x86-64 with AVX2'. The user's own
    ONEDNN_MAX_CPU_ISA always stands."""
    if ISA_VARIABLE in os.environ:
        decision = "pinned" if os.environ[ISA_VARIABLE].upper() == PINNED_ISA else "user"
    elif os.environ.get(NATIVE_FLAG, "") == "1":
        decision = "native"
    elif platform.machine().lower() not in X86_64 or not _has_avx2():
        decision = "not x86-64 with AVX2"
    else:
        os.environ[ISA_VARIABLE] = PINNED_ISA
        decision = "pinned"
    _decision["torch_kernels"] = decision
    return decision


def kernel_setting() -> dict[str, Any]:
    """The kernel setting in force, for result files' provenance: what pin_kernels decided, the
    oneDNN cap and the native flag as the environment holds them."""
    decision = _decision.get("torch_kernels") or pin_kernels()
    return {"torch_kernels": decision, ISA_VARIABLE: os.environ.get(ISA_VARIABLE),
            NATIVE_FLAG: os.environ.get(NATIVE_FLAG)}
