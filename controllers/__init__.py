"""Controllers: the PID law, waypoint tracking and offline gain tuning (pure numerical code)."""

from controllers.gains import ControllerGains, GainsError, load_gains, save_gains
from controllers.pid import PID, PIDGains
from controllers.tracking import LanePath, SpeedReference, WaypointTracker

__all__ = [
           "PID",
           "ControllerGains",
           "GainsError",
           "LanePath",
           "PIDGains",
           "SpeedReference",
           "WaypointTracker",
           "load_gains",
           "save_gains",
]
