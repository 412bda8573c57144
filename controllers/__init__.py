"""Controllers: the PID law, waypoint tracking, model predictive tracking and offline gain
design (pure numerical code).

Nothing here knows MuJoCo: the simulator side (hrl_mujoco) passes signals in and applies the
commands; identification and design work on arrays.
"""

from .gains import ControllerGains, GainsError, gains_to_dict, load_gains
from .pid import PID, PIDGains
from .tracking import LanePath, SpeedReference, WaypointTracker

_MPC = ("MPCTracker", "TrackingMPC")  # controllers/mpc.py loads python-control and SciPy


def __getattr__(name: str):
    if name in _MPC:
        from . import mpc

        return getattr(mpc, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "PID",
    "ControllerGains",
    "GainsError",
    "LanePath",
    "MPCTracker",
    "PIDGains",
    "SpeedReference",
    "TrackingMPC",
    "WaypointTracker",
    "gains_to_dict",
    "load_gains",
]
