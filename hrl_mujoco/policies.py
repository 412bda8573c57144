"""Policies that the verbs run: the slot-based rule (``slot-pid``) and trained run folders.

The slot rule is the paper's rule baseline and the agents' warm-start policy. It reads only the
observation (so observation noise affects it as it affects the agents): the option from the gap
(slot) in the target lane, the choice from distances and speeds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco import planner
from hrl_mujoco.config import ScenarioConfig
from hrl_mujoco.mjcf_scenes import traffic_footprint
from hrl_mujoco.vehicle import load_vehicle

# Observation layout (hrl_mujoco/env.py): v_e, lane_e, then per car v, d, d_ratio, lane.
OBSTACLE, CAR_A, CAR_B = 2, 6, 10

SLOT_MARGIN = 1.0  # m added to the safe range on each side of the slot (rule choice)
CLOSING_TIME = 2.0  # s; a car closing at dv m/s needs dv * CLOSING_TIME more room
# During a lane change the ego's front passes the obstacle's rear when it has covered this
# fraction of the change's distance or less (the quintic path is then 0.8 of the way across).
LANE_CHANGE_CLEAR_FRACTION = 0.7


class SlotPolicy:
    """Change lanes when the slot beside the ego is free and there is a reason to; else follow."""

    def __init__(self, config: ScenarioConfig | None = None):
        config = config or ScenarioConfig()
        self.safe_moving = config.safe_distance_moving
        self.safe_stopped = config.safe_distance_stopped
        self.target_lane = config.target_lane
        self.max_decel = config.max_decel
        self.max_jerk = config.max_jerk
        # Centre-to-centre distance at which the ego's front meets the obstacle's rear.
        self.bumper_distance = 0.5 * load_vehicle(config.vehicle).length + traffic_footprint()[0]

    def reset(self) -> None:
        """Stateless; kept so every policy has the same interface."""

    def slot_free(self, obs: np.ndarray) -> bool:
        v_e = float(obs[0])
        for k in (CAR_A, CAR_B):
            v, d, lane = float(obs[k]), float(obs[k + 1]), round(float(obs[k + 3]))
            if lane != self.target_lane:
                continue
            ahead_needed = self.safe_moving + SLOT_MARGIN + max(v_e - v, 0.0) * CLOSING_TIME
            behind_needed = self.safe_moving + SLOT_MARGIN + max(v - v_e, 0.0) * CLOSING_TIME
            if -behind_needed < d < ahead_needed:
                return False
        return True

    def _follow_choice(self, v_e: float, leader_d: float, leader_v: float, safe: float) -> int:
        """The longest follow choice that still ends (and can stop) outside the safe range."""
        for choice in (0, 1):
            distance, speed = planner.FOLLOW_CHOICES[choice]
            duration = distance / max(0.5 * (v_e + speed), 0.5)
            gap_after = leader_d + leader_v * duration - distance
            # Braking distance with the jerk-limited reference: the ramp into full deceleration
            # (max_decel / max_jerk seconds) costs about half that time at speed.
            stopping = (speed * speed / (2.0 * self.max_decel)
                        + 0.5 * speed * self.max_decel / self.max_jerk) if leader_v < 0.5 else 0.0
            if gap_after - stopping >= safe + SLOT_MARGIN:
                return choice
        return planner.WAIT

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        v_e, lane_e = float(obs[0]), round(float(obs[1]))
        if lane_e == self.target_lane:
            # Follow on to the goal, keeping the safe range to the nearest car ahead.
            ahead = [(float(obs[k + 1]), float(obs[k])) for k in (CAR_A, CAR_B)
                     if round(float(obs[k + 3])) == self.target_lane and obs[k + 1] > 0.0]
            if not ahead:
                return planner.FOLLOW, 0
            d, v = min(ahead)
            return planner.FOLLOW, self._follow_choice(v_e, d, v, self.safe_moving)
        d_obstacle = float(obs[OBSTACLE + 1])
        if d_obstacle > 0.0 and self.slot_free(obs):
            for choice in planner.choices_by_speed_fit(v_e):
                distance = planner.LANE_CHANGE_CHOICES[choice][0]
                if d_obstacle - self.bumper_distance >= LANE_CHANGE_CLEAR_FRACTION * distance:
                    return planner.LANE_CHANGE, choice
        if d_obstacle <= 0.0:
            return planner.FOLLOW, 0
        return planner.FOLLOW, self._follow_choice(v_e, d_obstacle, 0.0, self.safe_stopped)


def load_policy(spec: str) -> tuple[str, Any, dict[str, Any]]:
    """'slot-pid' or a trained run folder -> (label, policy, the scenario fields it runs in).

    The scenario fields are those the run trained with (control, gains), without its noise:
    the caller chooses the noise. A bad or missing checkpoint is a UserError.
    """
    if spec == "slot-pid":
        return spec, SlotPolicy(), {}
    from hrl_mujoco.agent.greedy import load_checkpoint_policy
    from hrl_mujoco.env import OBS_SIZE

    policy = load_checkpoint_policy(spec, obs_size=OBS_SIZE)
    overrides = {k: v for k, v in policy.env_overrides.items() if k != "noise_std"}
    folder = Path(spec)
    name = folder.parent.name if folder.name == "run" else folder.name  # table cells: <cell>/run
    return f"{policy.method} ({name})", policy, overrides
