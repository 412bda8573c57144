"""torch's oneDNN kernels are held to AVX2 in a training process unless asked otherwise
(hrl_mujoco/base/kernels.py). Whether that gives the same curve across CPU kinds is the
benchmark's and docs/reproducibility.md's measurement, not a test's."""

import json
import os
import platform
import subprocess
import sys

import pytest

from hrl_mujoco.base import kernels

X86_AVX2 = platform.machine().lower() in kernels.X86_64 and kernels._has_avx2()


def _features() -> dict:
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__ as features
    return features


def _train(tmp_path, extra: dict[str, str]) -> tuple[dict, str]:
    """A 3-episode training run (one warm-start episode, then the LSTM acts and learns) in a
    fresh process with oneDNN's verbose log on: its recorded kernel setting and the ISA line
    oneDNN printed when it made its first primitive."""
    env = {k: v for k, v in os.environ.items()
           if k not in (kernels.ISA_VARIABLE, kernels.NATIVE_FLAG)}
    env.update(ONEDNN_VERBOSE="1", **extra)
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "hrl_mujoco.cli", "train", "--method",
                           "hddqn-pid-lstm", "--episodes", "3", "--warmup-episodes", "1",
                           "--out", str(out), "--quiet"], env=env, capture_output=True,
                          text=True, timeout=300, check=True)
    isa = [line for line in done.stdout.splitlines() if ",isa:" in line]
    setting = json.loads((out / "config.json").read_text())["provenance"]["machine"]["kernels"]
    return setting, isa[0] if isa else ""


@pytest.mark.skipif(not X86_AVX2, reason="the cap applies to x86-64 CPUs with AVX2")
def test_a_training_process_runs_onednn_at_avx2_and_records_it(tmp_path):
    setting, isa = _train(tmp_path, {})
    assert setting == {"torch_kernels": "pinned", "ONEDNN_MAX_CPU_ISA": "AVX2",
                       "HRL_MUJOCO_NATIVE_KERNELS": None}
    assert isa.endswith("isa:Intel AVX2"), isa  # oneDNN itself says which code it runs


@pytest.mark.skipif(not (X86_AVX2 and _features().get("AVX512F")),
                    reason="native and pinned kernels differ only on an AVX-512 CPU")
def test_native_kernels_on_request_run_the_machines_own(tmp_path):
    setting, isa = _train(tmp_path, {kernels.NATIVE_FLAG: "1"})
    assert setting["torch_kernels"] == "native" and setting["ONEDNN_MAX_CPU_ISA"] is None
    assert "AVX-512" in isa, isa


@pytest.fixture
def fresh(monkeypatch):
    """pin_kernels on this process's environment, undone after the test."""
    monkeypatch.setattr(kernels, "_decision", {})
    return monkeypatch


def test_the_users_own_cap_stands(fresh):
    monkeypatch = fresh
    monkeypatch.setenv(kernels.ISA_VARIABLE, "SSE41")
    monkeypatch.delenv(kernels.NATIVE_FLAG, raising=False)
    assert kernels.pin_kernels() == "user"
    assert os.environ[kernels.ISA_VARIABLE] == "SSE41"


def test_native_flag_leaves_the_environment_alone(fresh):
    monkeypatch = fresh
    monkeypatch.delenv(kernels.ISA_VARIABLE, raising=False)
    monkeypatch.setenv(kernels.NATIVE_FLAG, "1")
    assert kernels.pin_kernels() == "native"
    assert kernels.ISA_VARIABLE not in os.environ


@pytest.mark.skipif(not X86_AVX2, reason="the cap applies to x86-64 CPUs with AVX2")
def test_the_default_sets_the_cap(fresh):
    monkeypatch = fresh
    monkeypatch.delenv(kernels.ISA_VARIABLE, raising=False)
    monkeypatch.delenv(kernels.NATIVE_FLAG, raising=False)
    assert kernels.pin_kernels() == "pinned"
    assert os.environ[kernels.ISA_VARIABLE] == "AVX2"
