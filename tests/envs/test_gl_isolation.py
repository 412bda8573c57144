"""A crash that must not come back: no OpenGL driver in processes that do not render, and
rendering then training in one process survives.

The crash (hrl_mujoco/base/triton_guard.py): Mesa's EGL or OSMesa driver puts Debian's libLLVM-15 in
the global symbol scope, and the CUDA build of torch then loads triton's own LLVM on the first
optimizer, which binds to LLVM 15 and segfaults. On a CPU build of torch (no triton) the second
test cannot crash, but the first still fails if anything loads the GL driver at import again.
"""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # subprocesses that train and render: the full run only

# Shared objects of the GL driver stack that bring in (or are) the system LLVM. (With the user's
# MUJOCO_GL=egl, ``import mujoco`` loads libEGL and Mesa's EGL front end, libEGL_mesa: that is
# MuJoCo's doing and harmless; the rasteriser and its LLVM only load with a display.)
GL_DRIVER_LIBRARIES = ("libLLVM", "swrast_dri", "libOSMesa", "libgallium")

TRAIN_AND_EVALUATE = """
import numpy as np
from hrl_mujoco.agent.dqn import DQNConfig, make_agent
from hrl_mujoco.envs.lane_change import LaneChangeEnv, obs_scale
from hrl_mujoco.agent.policies import SlotPolicy
env = LaneChangeEnv()
obs, _ = env.reset(seed=0)
env.step(SlotPolicy()(obs))
agent = make_agent(True, obs_scale(env.config), 3, DQNConfig(lstm_size=8, hidden=(8,)))
maps = open("/proc/self/maps").read()
print(",".join(lib for lib in {libs} if lib in maps))
"""

RENDER_THEN_TRAIN = """
import importlib.util, sys
from hrl_mujoco.agent.dqn import DQNConfig, make_agent
from hrl_mujoco.envs.lane_change import LaneChangeEnv, obs_scale
env = LaneChangeEnv(render_mode="rgb_array")
env.reset(seed=0)
frame = env.render()
agent = make_agent(True, obs_scale(env.config), 3, DQNConfig(lstm_size=8, hidden=(8,)))
frame = env.render()  # and rendering still works after the optimizer
print(frame.shape, importlib.util.find_spec("triton") is not None, "triton" in sys.modules)
"""


CALLER_RENDERS_THEN_TRAINS = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1"/></worldbody></mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
renderer = mujoco.Renderer(m, 64, 64)  # the caller's own renderer: the GL driver is loaded
renderer.update_scene(d)
renderer.render()
from hrl_mujoco.agent.training import TrainConfig, train
train(TrainConfig(out={out!r}, episodes=3, warmup_episodes=1, lstm_size=8, hidden="8",
                  quiet=True))
print("trained")
"""


def run(code: str, mujoco_gl: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    if mujoco_gl:
        env["MUJOCO_GL"] = mujoco_gl
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=300, check=False)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
@pytest.mark.parametrize("mujoco_gl", [None, "egl"])
def test_training_and_evaluation_load_no_gl_driver(mujoco_gl):
    proc = run(TRAIN_AND_EVALUATE.format(libs=GL_DRIVER_LIBRARIES), mujoco_gl)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == ""  # none of the driver's libraries is mapped


@pytest.mark.parametrize("mujoco_gl", [None, "egl"])
def test_rendering_then_training_in_one_process_survives(mujoco_gl):
    from hrl_mujoco.envs.rendering import RenderError, select_backend

    try:
        select_backend()
    except RenderError as exc:
        pytest.skip(f"no OpenGL backend here: {exc}")
    proc = run(RENDER_THEN_TRAIN, mujoco_gl)
    assert proc.returncode == 0, f"rc {proc.returncode}: {proc.stderr[-2000:]}"
    shape, triton_installed, triton_loaded = proc.stdout.strip().rsplit(" ", 2)
    assert shape.startswith("(480, 640, 3)")
    assert triton_loaded == triton_installed  # loaded (isolated) wherever it is installed


def test_training_after_the_callers_own_rendering_survives(tmp_path):
    from hrl_mujoco.envs.rendering import backend_works

    if not backend_works("egl"):
        pytest.skip("no EGL here")
    proc = run(CALLER_RENDERS_THEN_TRAINS.format(out=str(tmp_path / "run")), "egl")
    assert proc.returncode == 0, f"rc {proc.returncode}: {proc.stderr[-2000:]}"
    assert proc.stdout.strip() == "trained"
