"""The ``hrl-mujoco`` command line: one entry point, one verb per job. Parse, call, print.

Each verb's arguments are one dataclass with a line of help per field (CleanRL style); the
parser is built from it (hrl_mujoco/cli/arguments.py). Each verb, its arguments and its
``cmd_`` function live in a module of their own in this folder; this module holds the table of
verbs, the parser and ``main``. The work is done by library functions elsewhere in the
package; nothing imports the command line. Any user mistake (a bad argument, config value or
file) ends with one line on stderr and exit code 2; nothing already written is touched.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from typing import Any

from hrl_mujoco import __version__
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.provenance import begin
from hrl_mujoco.cli.arguments import add_dataclass_args
from hrl_mujoco.cli.bench import BenchArgs, cmd_bench
from hrl_mujoco.cli.benchmark import BenchmarkArgs, cmd_benchmark
from hrl_mujoco.cli.evaluate import EvaluateArgs, RenderArgs, cmd_evaluate, cmd_render
from hrl_mujoco.cli.pipeline import PipelineArgs, cmd_pipeline
from hrl_mujoco.cli.recording import recorded_command, remember_argv, scenario_record
from hrl_mujoco.cli.report import ReportArgs, cmd_report
from hrl_mujoco.cli.scenario_study import ScenarioStudyArgs, cmd_scenario_study
from hrl_mujoco.cli.studies import (
    SweepArgs,
    TableArgs,
    TransferArgs,
    cmd_sweep,
    cmd_table,
    cmd_transfer,
)
from hrl_mujoco.cli.train import TrainArgs, cmd_train
from hrl_mujoco.cli.tuning import TunePidArgs, cmd_tune_pid
from hrl_mujoco.cli.vehicle_check import VehicleCheckArgs, cmd_vehicle_check

DESCRIPTION = ("a MuJoCo testbed for hierarchical RL trajectory planning (urban lane change): "
               "train, evaluate, render, tune PID gains, reproduce Table I")


@dataclasses.dataclass(frozen=True)
class Verb:
    """A verb: its arguments dataclass (whose docstring is the verb's help line), the function
    that runs it (exit code back), and whether it runs a network (then torch gets one CPU
    thread, as training sets it in TrainConfig.threads: torch's default, a thread per core, is
    slower for these small networks)."""

    args: type
    run: Callable[[Any], int]
    network: bool = False


# Every verb, in the order help lists them: a new verb is one line here (and its import).
VERBS: dict[str, Verb] = {
    "pipeline": Verb(PipelineArgs, cmd_pipeline, network=True),
    "train": Verb(TrainArgs, cmd_train),
    "evaluate": Verb(EvaluateArgs, cmd_evaluate, network=True),
    "render": Verb(RenderArgs, cmd_render, network=True),
    "tune-pid": Verb(TunePidArgs, cmd_tune_pid),
    "table": Verb(TableArgs, cmd_table, network=True),
    "sweep": Verb(SweepArgs, cmd_sweep, network=True),
    "transfer": Verb(TransferArgs, cmd_transfer, network=True),
    "bench": Verb(BenchArgs, cmd_bench),
    "vehicle-check": Verb(VehicleCheckArgs, cmd_vehicle_check),
    "report": Verb(ReportArgs, cmd_report),
    "scenario-study": Verb(ScenarioStudyArgs, cmd_scenario_study, network=True),
    "benchmark": Verb(BenchmarkArgs, cmd_benchmark, network=True),
}

NETWORK_VERBS = frozenset(name for name, verb in VERBS.items() if verb.network)


def _one_torch_thread() -> None:
    import torch

    torch.set_num_threads(1)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UserError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hrl-mujoco", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"hrl-mujoco {__version__}")
    sub = parser.add_subparsers(dest="verb", required=True, parser_class=_Parser,
                                metavar="VERB")
    for name, verb in VERBS.items():
        p = sub.add_parser(name, help=verb.args.__doc__, description=verb.args.__doc__)
        add_dataclass_args(p, verb.args)
    return parser


def _verb_list() -> str:
    lines = [f"hrl-mujoco {__version__}: {DESCRIPTION}", "", "verbs:"]
    lines += [f"  {name:<13} {verb.args.__doc__}" for name, verb in VERBS.items()]
    lines += ["", "hrl-mujoco VERB --help shows a verb's flags."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from hrl_mujoco.controllers.gains import GainsError

    argv = sys.argv[1:] if argv is None else argv
    remember_argv(argv)
    if not argv:
        print(_verb_list())
        return 0
    try:
        ns = build_parser().parse_args(argv)
        verb = VERBS[ns.verb]
        if verb.network:
            _one_torch_thread()
        cls = verb.args
        args = cls(**{f.name: getattr(ns, f.name) for f in dataclasses.fields(cls)})
        begin(recorded_command(every_flag=True), scenario_record(args))
        return verb.run(args)
    except (UserError, GainsError, ValueError) as exc:
        print(f"hrl-mujoco: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hrl-mujoco: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"hrl-mujoco: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
