"""``hrl-mujoco train``: train a (hierarchical) Double DQN agent on the lane change or on
CommonRoad scenario files, and checkpoint it (its arguments: TrainArgs, hrl_mujoco/cli/
arguments.py's beside the scenario flags it shares, with the split's flags of
hrl_mujoco/cli/scenario_split.py)."""

from __future__ import annotations

import dataclasses
import sys

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.cli.arguments import TrainArgs as BaseTrainArgs
from hrl_mujoco.cli.common import print_json
from hrl_mujoco.cli.scenario_files import file_config, is_scenario_file
from hrl_mujoco.cli.scenario_split import SplitArgs, split_scenario


@dataclasses.dataclass
class TrainArgs(SplitArgs, BaseTrainArgs):
    """Train a (hierarchical) Double DQN agent (Algorithm 1) and checkpoint it."""


def validation_files(a: TrainArgs) -> list[str]:
    """The files ``--validate-every`` drives: the validation part of the split whose train
    part ``--split train`` trains on ([] without --validate-every); UserError otherwise."""
    if not a.validate_every:
        return []
    if a.split != "train":
        raise UserError("--validate-every needs --scenario FOLDER --split train (it drives the "
                        "split's validation part); leave it out or give both")
    return split_scenario(dataclasses.replace(a, split="validation"))[0]


def cmd_train(a: TrainArgs) -> int:
    from hrl_mujoco.agent.training import train

    if a.noise_std is not None and not a.noise_std >= 0.0:
        raise UserError(f"--noise-std must be >= 0, got {a.noise_std!r}")
    files = is_scenario_file(a.scenario)
    paths, split = split_scenario(a)  # UserError for --split without a folder
    validated = validation_files(a)
    config = file_config(a) if files else a.scenario_config()
    if not a.quiet:
        from hrl_mujoco.studies.pipeline import training_note

        note = training_note(a.warmup_episodes)
        if files:
            note = note.replace("the slot rule", "the CommonRoad rule").replace(
                "success", "success (goal)", 1)
        print(f"train: {note}", file=sys.stderr)
    try:
        if files:
            from hrl_mujoco.agent.scenario_training import train_scenarios

            summary = train_scenarios(a.train_config(), paths, config, a.noise_level(),
                                      split=split, validation_files=validated)
        else:
            from hrl_mujoco.envs.scenarios import parse_set

            summary = train(a.train_config(), config, a.noise_level(),
                            user_fields=parse_set(a.set or []))
    except KeyboardInterrupt as exc:  # the checkpoint is saved; training said where
        return 128 + getattr(exc, "signum", 2)  # 130 for SIGINT, 143 for SIGTERM
    print_json(summary)
    print(f"score the agent without exploration: hrl-mujoco evaluate --checkpoint {a.out}",
          file=sys.stderr)
    return 0
