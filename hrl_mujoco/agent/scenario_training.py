"""``hrl-mujoco train --scenario FILE.xml|FOLDER|A.xml,B.xml``: the lane-change training loop
(hrl_mujoco/agent/training.py, Algorithm 1) on CommonRoad scenario files.

The env is ``ScenarioTaskEnv`` (hrl_mujoco/envs/commonroad/task.py): the files' episodes with
the scenario-file rewards; each training episode's env seed (``episode_seed``) draws its file.
The agent's option count is the env's (3: follow, change left, change right) and its input the
observation (``OBS_SIZE`` values), scaled by ``OBS_SCALE``. The warm-start episodes act with the
CommonRoad rule (hrl_mujoco/agent/commonroad_rule.py); ``--demo-margin`` /
``--pretrain-updates`` learn from them as DQfD does, as for the lane-change methods. Checkpoints, ``--resume`` and
progress.csv are the lane-change training's; config.json and the checkpoint also hold
``scenario_files`` and ``scenario_ids`` (and ``split``, the split's record, for ``train
--split PART``), and a resume must name the same files.

Methods: the waypoint methods over PID tracking (hddqn-pid-lstm, hddqn-pid, ddqn-pid), and
hddqn-mpc-lstm, the same waypoints tracked by the env's MPC. hddqn drives direct-control
primitives, which the scenario-file env does not have; it is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.agent.methods import METHODS
from hrl_mujoco.agent.training import TrainConfig, Trainer
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs.config import ScenarioConfig

PID_METHODS = ("hddqn-pid-lstm", "hddqn-pid", "ddqn-pid")
MPC_METHOD = "hddqn-mpc-lstm"  # the same waypoints, tracked by the MPC
SCENARIO_METHODS = (*PID_METHODS, MPC_METHOD)
REFUSED = {"hddqn": "it drives direct-control primitives, which the scenario-file env does "
                    "not have (its actions are tracked waypoints)"}


class CommonRoadRulePolicy:
    """The CommonRoad rule as an observation -> action policy of ``env`` (it reads the env's
    state, not the observation)."""

    def __init__(self, env: Any):
        self.env = env

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> tuple[int, int]:
        return commonroad_rule(self.env)


def check_checkpoint_observation(checkpoint: str, obs_size: int) -> None:
    """A run trained on scenario files whose observation size is not the env's, refused in one
    line (UserError): its networks' input is another observation."""
    from hrl_mujoco.envs.commonroad.observation import OBS_SIZE

    if obs_size != OBS_SIZE:
        raise UserError(f"checkpoint {checkpoint} was trained on observations of {obs_size} "
                        f"values; this env gives {OBS_SIZE}: train again")


def check_scenario_training(a: TrainConfig, config: ScenarioConfig, noise_std: float) -> None:
    """What training on scenario files cannot do, refused in one line (UserError)."""
    if a.method in REFUSED:
        raise UserError(f"--method {a.method} cannot train on scenario files: "
                        f"{REFUSED[a.method]}; use one of {', '.join(SCENARIO_METHODS)}")
    if a.randomize:
        raise UserError("--randomize is not available with scenario files (the file gives "
                        "the conditions)")
    if noise_std:
        raise UserError("observation noise is not available with scenario files: leave out "
                        "--noise and --noise-std")
    mpc = a.method == MPC_METHOD
    if config.control.controller != ("mpc" if mpc else "pid") or config.control.mode != "pid":
        raise UserError("scenario files are driven by PID-tracked waypoints (MPC-tracked with "
                        f"--method {MPC_METHOD}): leave out --controller and control")


class ScenarioTrainer(Trainer):
    """``Trainer`` in ``ScenarioTaskEnv`` on ``files`` (a file, a folder or a list); with
    ``actions`` 'proposals' in ``ProposalTaskEnv`` (agent/proposal_actions.py), with the
    planner's bounds on the tracker and the planner's demonstrations as the warm start."""

    ACTIONS = ("waypoints", "proposals")

    def __init__(self, a: TrainConfig, files: str | Path | list, scenario: ScenarioConfig |
                 None = None, noise_std: float = 0.0, split: dict[str, Any] | None = None,
                 validation_files: list[str] | None = None):
        """``split``: the record of the split ``files`` are a part of
        (hrl_mujoco/envs/commonroad/split.py Split.record), kept in config.json and the
        checkpoint; ``validation_files``: the files ``--validate-every`` drives (the split's
        validation part)."""
        config = scenario or ScenarioConfig()
        if a.actions == "proposals":  # the planner's tracker bounds, as its law plans with
            from hrl_mujoco.agent.commonroad_planner import planner_config

            config = planner_config(config)
        self.split = split
        self.validation_files = list(validation_files or [])
        if a.method in METHODS:
            check_scenario_training(a, config.replace(**METHODS[a.method].env_overrides),
                                    noise_std)
        self.files = files
        super().__init__(a, config, noise_std)

    def _make_env(self, config: ScenarioConfig, files: list | None = None) -> Any:
        """The env on the run's files (or on ``files``: a validation file)."""
        import warnings

        from hrl_mujoco.agent.proposal_actions import ProposalTaskEnv
        from hrl_mujoco.envs.commonroad.task import ScenarioTaskEnv

        env_class = ProposalTaskEnv if self.args.actions == "proposals" else ScenarioTaskEnv
        with warnings.catch_warnings():  # the ignored elements: evaluate and bench list them
            warnings.simplefilter("ignore")
            return env_class(scenario=self.files if files is None else files, config=config)

    def _obs_scale(self) -> np.ndarray:
        from hrl_mujoco.envs.commonroad.task import obs_scale

        return obs_scale()

    def _warm_policy(self, env: Any) -> Any:
        if self.args.actions == "proposals":
            from hrl_mujoco.agent.proposal_actions import PlannerDemoPolicy

            return PlannerDemoPolicy(env)
        return CommonRoadRulePolicy(env)

    def _recorded_extra(self) -> dict[str, Any]:
        extra = {"scenario_files": [str(p) for p in self.env.files],
                 "scenario_ids": [sc.scenario_id for sc in self.env.scenarios]}
        if self.split is not None:
            extra["split"] = self.split
        return extra

    def _prepare_out(self) -> dict[str, Any] | None:
        ckpt = super()._prepare_out()
        if ckpt is not None:
            theirs = ckpt.get("scenario_ids")
            mine = self._recorded_extra()["scenario_ids"]
            if theirs != mine:
                raise UserError(f"{self.out} was trained on scenarios {theirs}, not {mine}; "
                                f"it cannot be resumed on these files")
        return ckpt


def train_scenarios(a: TrainConfig, files: str | Path | list,
                    scenario: ScenarioConfig | None = None, noise_std: float = 0.0,
                    split: dict[str, Any] | None = None,
                    validation_files: list[str] | None = None) -> dict[str, Any]:
    """Algorithm 1 on scenario files (``train`` for them; ``split``: the record of the split
    they are a part of; ``validation_files``: what ``--validate-every`` drives); returns the
    summary."""
    return ScenarioTrainer(a, files, scenario, noise_std, split, validation_files).run()
