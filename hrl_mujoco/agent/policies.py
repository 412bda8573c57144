"""Policies that the verbs run: the slot-based rule (``slot-pid``) and trained run folders.

The slot rule is the paper's rule baseline and the agents' warm-start policy. It reads only the
observation (so observation noise affects it as it affects the agents): the option from the gap
(slot) in the target lane, the choice from distances and speeds.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs import planner
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.mjcf_scenes import traffic_footprint

# Observation layout (hrl_mujoco/envs/lane_change.py): v_e, lane_e, then per car v, d, d_ratio, lane.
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
        self.safe_moving = config.observation.safe_distance_moving
        self.safe_stopped = config.observation.safe_distance_stopped
        self.target_lane = config.road.target_lane
        self.max_decel = config.control.max_decel
        self.max_jerk = config.control.max_jerk
        self.choices = config.choices
        # Centre-to-centre distance at which the ego's front meets the obstacle's rear.
        self.bumper_distance = 0.5 * config.vehicle_params.length + traffic_footprint()[0]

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
            distance, speed = self.choices.follow[choice]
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
            for choice in planner.choices_by_speed_fit(v_e, self.choices):
                distance = self.choices.lane_change[choice][0]
                if d_obstacle - self.bumper_distance >= LANE_CHANGE_CLEAR_FRACTION * distance:
                    return planner.LANE_CHANGE, choice
        if d_obstacle <= 0.0:
            return planner.FOLLOW, 0
        return planner.FOLLOW, self._follow_choice(v_e, d_obstacle, 0.0, self.safe_stopped)


class DirectSlotPolicy:
    """The slot rule over the direct-control primitives (planner.DIRECT_PRIMITIVES): the
    warm-start policy of the direct-control method, and its hand-written baseline.

    It sees only the observation, which holds no heading and only the lane id, so it keeps its
    own estimate of the car's lateral offset and heading, dead-reckoned from its own steering
    and the observed speed (kinematic bicycle over each held primitive), and pulled back into
    the observed lane when the two disagree. A guidance law asks for the heading that closes
    the lateral error over GUIDANCE_DISTANCE; the primitive whose heading change comes nearest
    is held, else the wheel stays straight and the speed is kept with the drive primitives.
    The lane change starts when the slot rule's slot is free and the obstacle is near.
    """

    GUIDANCE_DISTANCE = 8.0  # m, the lateral error is closed over this distance
    MAX_HEADING = 0.25  # rad, the largest heading the guidance asks for
    CRUISE_SPEED = 4.5  # m/s, about the follow choices' 17 km/h
    CHANGE_DISTANCE = 30.0  # m, obstacle distance below which the change starts (slot free)

    def __init__(self, config: ScenarioConfig | None = None):
        config = config or ScenarioConfig()
        self.slot = SlotPolicy(config)
        self.lane_width = config.road.lane_width
        self.hold = config.control.direct_hold_time
        self.target_lane = config.road.target_lane
        self.wheelbase = config.vehicle_params.wheelbase
        self.safe_stopped = config.observation.safe_distance_stopped
        self.reset()

    def reset(self) -> None:
        self.y = 0.0  # m, estimated offset from the ego lane's centre (left +)
        self.heading = 0.0  # rad
        self.changing = False

    def _advance(self, speed: float, steer: float) -> None:
        """The estimate after holding ``steer`` for one primitive at ``speed``."""
        turn = speed * math.tan(steer) / self.wheelbase * self.hold
        self.y += speed * self.hold * math.sin(self.heading + 0.5 * turn)
        self.heading += turn

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        v_e, lane_e = max(float(obs[0]), 0.0), round(float(obs[1]))
        # The observed lane bounds the estimate.
        low, high = (lane_e - 0.5) * self.lane_width, (lane_e + 0.5) * self.lane_width
        self.y = min(max(self.y, low), high)
        d_obstacle = float(obs[OBSTACLE + 1])
        if (not self.changing and lane_e != self.target_lane and 0.0 < d_obstacle
                < self.CHANGE_DISTANCE and self.slot.slot_free(obs)):
            self.changing = True
        lane = self.target_lane if self.changing or lane_e == self.target_lane else 0
        error = lane * self.lane_width - self.y
        wanted = max(-self.MAX_HEADING, min(self.MAX_HEADING,
                                            math.atan2(error, self.GUIDANCE_DISTANCE)))
        # The steering primitive whose heading change comes nearest the wanted one, against
        # keeping the wheel straight.
        candidates = [(planner.LANE_CHANGE, c) for c in range(3)]
        step = v_e * self.hold / self.wheelbase
        best = min(candidates, key=lambda oc: abs(
            self.heading + step * math.tan(planner.DIRECT_PRIMITIVES[oc[0]][oc[1]][0]) - wanted))
        best_steer = planner.DIRECT_PRIMITIVES[best[0]][best[1]][0]
        if abs(self.heading + step * math.tan(best_steer) - wanted) < abs(self.heading - wanted):
            self._advance(v_e, best_steer)
            return best
        # Straight: keep the speed, and stop short of the obstacle while the slot is taken.
        blocked = lane_e != self.target_lane and not self.changing and d_obstacle > 0.0
        # Wait at the safe range to the stopped car: room to change lanes from there.
        stopping = v_e * v_e / (2.0 * 3.0) + v_e * self.hold
        if blocked and d_obstacle - stopping < self.safe_stopped:
            choice = 2  # brake
        elif v_e < self.CRUISE_SPEED - 0.3 and not (
                blocked and d_obstacle - stopping < self.safe_stopped + 4.0):
            choice = 0  # accelerate
        elif v_e > self.CRUISE_SPEED + 0.5:
            choice = 2
        else:
            choice = 1  # cruise
        self._advance(v_e, 0.0)
        return planner.FOLLOW, choice


def rule_policy(rule: str, config: ScenarioConfig | None = None) -> SlotPolicy | DirectSlotPolicy:
    """A method's rule ('slot' or 'direct-slot') for a scenario."""
    return DirectSlotPolicy(config) if rule == "direct-slot" else SlotPolicy(config)


class ExternalPolicy:
    """A policy from outside the project, as (option, choice): a function from observation to
    action, or an object with ``predict(obs)`` (an SB3 model's returns (action, state)). An
    action is a pair (option, choice) or a flat index option * 3 + choice."""

    def __init__(self, act: Any, label: str):
        self._act, self.label = act, label
        self._reset = getattr(act, "reset", None)

    def reset(self) -> None:
        if callable(self._reset):
            self._reset()

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        if hasattr(self._act, "predict"):
            action = self._act.predict(obs)
            # SB3's predict gives (action, recurrent state); the state is None or an array.
            if (isinstance(action, tuple) and len(action) == 2
                    and (action[1] is None or np.ndim(action[1]) > 0)):
                action = action[0]
        else:
            action = self._act(obs)
        a = np.asarray(action).reshape(-1)
        if a.size == 1:
            return divmod(int(a[0]), 3)
        return int(a[0]), int(a[1])


class _DeterministicSB3:
    def __init__(self, model: Any):
        self.model = model

    def predict(self, obs: np.ndarray) -> Any:
        return self.model.predict(obs, deterministic=True)[0]


def load_sb3_model(path: str) -> Any:
    """A Stable-Baselines3 model from its .zip, without running code from the file: SB3
    cloudpickles some of a model's settings into it (the policy class, the spaces, schedules),
    so every such entry is replaced by a known object before SB3 reads the file; the weights
    are read with torch.load(weights_only=True) by SB3 itself."""
    import json
    import zipfile

    try:
        import stable_baselines3 as sb3
        from stable_baselines3.common.buffers import ReplayBuffer
        from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit
    except ImportError:
        raise UserError("--policy sb3:... needs Stable-Baselines3: pip install "
                        "'hrl-mujoco[sb3]'") from None
    from hrl_mujoco.envs.lane_change import LaneChangeEnv, LaneChangeFlatEnv

    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, zipfile.BadZipFile, ValueError) as exc:
        raise UserError(f"{path} is not a Stable-Baselines3 model (.zip): {exc}") from None
    module = str(data.get("policy_class", {}).get("__module__", ""))
    parts = module.split(".")
    algorithm = getattr(sb3, parts[1].upper(), None) if len(parts) > 2 else None
    if algorithm is None or parts[0] != "stable_baselines3":
        raise UserError(f"{path}: not a model of a Stable-Baselines3 algorithm ({module!r})")
    kind = str(data.get("action_space", {}).get(":type:", ""))
    env_class = LaneChangeFlatEnv if "Discrete'" in kind and "Multi" not in kind \
        else LaneChangeEnv
    env = env_class()
    known: dict[str, Any] = {
        "policy_class": algorithm.policy_aliases["MlpPolicy"],
        "observation_space": env.observation_space, "action_space": env.action_space,
        "lr_schedule": lambda _: 0.0, "exploration_schedule": lambda _: 0.0,
        "clip_range": lambda _: 0.2, "clip_range_vf": None,
        "train_freq": TrainFreq(1, TrainFrequencyUnit.STEP), "replay_buffer_class": ReplayBuffer}
    custom = {k: known.get(k) for k, v in data.items()
              if isinstance(v, dict) and ":serialized:" in v}
    try:
        return algorithm.load(path, custom_objects=custom, device="cpu")
    except Exception as exc:  # noqa: BLE001 - SB3's load raises many kinds
        raise UserError(f"{path}: Stable-Baselines3 could not load it: {exc}") from None


def load_external_policy(spec: str) -> ExternalPolicy:
    """'sb3:PATH.zip' or 'module:callable' (a module importable from here)."""
    import importlib

    if spec.startswith("sb3:"):
        path = spec[len("sb3:"):]
        if not Path(path).is_file():
            raise UserError(f"--policy {spec}: no such file {path}")
        return ExternalPolicy(_DeterministicSB3(load_sb3_model(path)), spec)
    module_name, _, attribute = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise UserError(f"--policy {spec}: cannot import {module_name} ({exc})") from None
    act = getattr(module, attribute, None)
    if act is None or not (callable(act) or hasattr(act, "predict")):
        raise UserError(f"--policy {spec}: {module_name} has no callable or predict() "
                        f"object '{attribute}'")
    return ExternalPolicy(act, spec)


# A run's training fields that the evaluation chooses, not the run: the observation noise and
# the vehicle model. Kept, a run's own ``dynamics`` would win over a config asking for
# MuJoCo, which is the default and so never among the config's overrides.
CALLERS_FIELDS = ("noise_std", "dynamics")


def load_policy(spec: str, config: ScenarioConfig | None = None, scenario_files: bool = False,
                safety_layer: bool = False) -> tuple[str, Any, ScenarioConfig]:
    """A rule method's name, a trained run folder or an outside policy -> (label, policy, the
    scenario it runs in).

    That scenario is the fields the method or run needs (control, gains; a run's noise and
    vehicle model are left out: the caller chooses them, so a run trained on a reduced model
    runs on MuJoCo unless ``config`` names another model) with ``config``'s own fields (those
    apart from the defaults) on top. A rule is made for that scenario (its distances,
    vehicle). A bad or missing checkpoint is a UserError, and so is a run trained on CommonRoad scenario files
    where ``scenario_files`` is False, or one trained in the lane-change env where it is True.
    ``safety_layer``: a run trained with ``--actions proposals`` drives through the planner's
    safety check (agent/safety_layer.py); any other policy is a UserError.
    """
    from hrl_mujoco.agent.methods import METHODS, RULE_METHODS

    config = config or ScenarioConfig()
    external = spec.startswith("sb3:") or (":" in spec and not Path(spec).exists())
    if safety_layer and (spec in RULE_METHODS or external):
        raise UserError(f"--safety-layer is for a run trained with --actions proposals, not "
                        f"{spec}: leave it out or give such a run with --checkpoint")
    if spec in RULE_METHODS:
        method = METHODS[spec]
        run = policy_scenario(method.env_overrides, config)
        return spec, rule_policy(method.rule, run), run
    if external:
        return spec, load_external_policy(spec), config
    from hrl_mujoco.agent.greedy import load_checkpoint_policy

    # The observation size is checked against the env the policy's own fields make (the
    # evaluation builds that env), when the env is built.
    policy = load_checkpoint_policy(spec)
    trained_on_files = bool(policy.meta.get("scenario_files"))
    if trained_on_files and not scenario_files:
        raise UserError(f"{spec} was trained on CommonRoad scenario files: run it with "
                        f"--scenario FILE.xml|FOLDER")
    if scenario_files and not trained_on_files:
        raise UserError(f"{spec} was trained in the lane-change env, not on scenario files")
    own = {k: v for k, v in policy.env_overrides.items() if k not in CALLERS_FIELDS}
    label = policy_label(policy)
    if policy.meta.get("args", {}).get("actions") == "proposals":
        from hrl_mujoco.agent.proposal_actions import ProposalPolicy
        from hrl_mujoco.agent.safety_layer import LABEL, SafeProposalPolicy

        # its actions are the planner's proposals
        policy = (SafeProposalPolicy if safety_layer else ProposalPolicy)(policy)
        label += f" + {LABEL}" if safety_layer else ""
    elif safety_layer:
        raise UserError(f"--safety-layer is for a run trained with --actions proposals; {spec} "
                        f"was trained with the env's own actions: leave it out")
    return label, policy, policy_scenario(own, config)


def policy_label(policy: Any) -> str:
    """A trained policy's name: its method, and what it was trained with (seed, observation
    noise, randomized conditions), e.g. ``hddqn-pid-lstm (training seed 0)``."""
    args = policy.meta.get("args", {})
    parts = [] if args.get("seed") is None else [f"training seed {args['seed']}"]
    if policy.noise_std:
        parts.append(f"noise {policy.noise_std:g}")
    parts += list(args.get("randomize") or [])
    return f"{policy.method} ({', '.join(parts)})" if parts else policy.method


def policy_scenario(own: dict[str, Any], config: ScenarioConfig) -> ScenarioConfig:
    """The scenario a policy runs in: its own fields (``own``, flat names), with the fields
    ``config`` sets apart from the defaults on top."""
    mine = config.overrides()
    if all(k in mine for k in own):  # the caller's fields cover the policy's own
        return config
    return ScenarioConfig.from_overrides(**{**own, **mine})
