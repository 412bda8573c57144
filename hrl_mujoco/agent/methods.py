"""The learning methods of the paper's Table I, as configurations of one agent and one loop.

A method fixes the network shape (hierarchical or flat, LSTM or not), the scenario overrides it
trains and runs in, and how the warm-start episodes act. Adding a method is adding a row here
(and its name to ``training.TrainArgs.method``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class MethodSpec:
    name: str
    hierarchical: bool  # options + planner networks; False: one network over the 6 pairs
    lstm: bool  # LSTM over the history; False: the flattened history into the FC layers
    env_overrides: dict[str, Any] = field(default_factory=dict)  # scenario fields it runs with
    # Warm-start episodes act with the slot rule (it plans PID waypoints); with direct control
    # there is no rule policy, so they act at random (epsilon 1) instead.
    slot_warm_start: bool = True
    summary: str = ""


METHODS: dict[str, MethodSpec] = {m.name: m for m in (
    MethodSpec("hddqn-pid-lstm", hierarchical=True, lstm=True,
               summary="hierarchical DDQN, LSTM over the history, PID waypoint tracking (paper)"),
    MethodSpec("hddqn-pid", hierarchical=True, lstm=False,
               summary="hierarchical DDQN, flattened history through FC layers, PID tracking"),
    MethodSpec("ddqn-pid", hierarchical=False, lstm=False,
               summary="flat DDQN over the 6 (option, choice) pairs, summed reward, PID tracking"),
    MethodSpec("hddqn", hierarchical=True, lstm=False, env_overrides={"control": "direct"},
               slot_warm_start=False,
               summary="hierarchical DDQN over held throttle/steer/brake primitives (no PID)"),
)}
