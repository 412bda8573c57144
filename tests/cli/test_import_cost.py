"""The command line's module and the package load neither torch nor python-control, SciPy's
signal module or matplotlib: ``--version``, ``--help`` and the verbs without a network or an
MPC do not pay for them."""

import subprocess
import sys

HEAVY = ("torch", "control", "scipy.signal", "matplotlib")


def test_the_cli_module_imports_no_heavy_library():
    code = ("import sys, hrl_mujoco.cli.main, hrl_mujoco.agent, hrl_mujoco.controllers; "
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_the_lazy_names_still_resolve():
    code = ("import sys; from hrl_mujoco.agent import DQNConfig, EpisodicReplayBuffer; "
            "from hrl_mujoco.controllers import MPCTracker; "
            "print(DQNConfig.__module__, EpisodicReplayBuffer.__module__, MPCTracker.__module__,"
            " 'torch' in sys.modules, 'control' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["hrl_mujoco.agent.dqn", "hrl_mujoco.agent.replay",
                   "hrl_mujoco.controllers.mpc", "True", "True"]
