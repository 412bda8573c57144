"""The command line a run was started with, as its result files record it: the typed arguments
(kept by main()) and the scenario flags behind them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hrl_mujoco.cli.arguments import NoiseArgs
from hrl_mujoco.cli.scenario_files import is_scenario_file

_argv: list[str] = []  # the arguments main() was called with


def remember_argv(argv: list[str]) -> None:
    """Keep the arguments main() was called with (what recorded_command writes)."""
    _argv[:] = argv


def recorded_command(every_flag: bool = False) -> str:
    """The command line that made a study's results (recorded in its outputs); an absolute
    path inside the working directory is written relative to it. ``--report-only`` is left
    out unless ``every_flag`` (the provenance record keeps the line as typed)."""
    here = Path.cwd()

    def shown(x: str) -> str:
        path = Path(x)
        if path.is_absolute() and path.is_relative_to(here):
            return str(path.relative_to(here))
        return x

    return "hrl-mujoco " + " ".join(shown(x) for x in _argv
                                    if every_flag or x != "--report-only")


def scenario_record(a: Any) -> dict[str, Any] | None:
    """The scenario flags a verb ran with, for the provenance record of its result files:
    preset or file, every --set value (parsed), and the vehicle, gains, model, tracker and
    noise flags. None for verbs without scenario flags."""
    from hrl_mujoco.envs.scenarios import PRESETS, parse_set

    record: dict[str, Any] = {}
    spec = getattr(a, "scenario", None)
    if isinstance(spec, str):
        record["preset" if spec in PRESETS else "file"] = spec
    if isinstance(getattr(a, "scenarios", None), str):
        record["files" if is_scenario_file(a.scenarios) else "presets"] = [
            s.strip() for s in a.scenarios.split(",") if s.strip()]
    if hasattr(a, "set"):
        try:
            record["set"] = parse_set(a.set or [])
        except ValueError:
            record["set"] = list(a.set or [])
    for name in ("vehicle", "gains", "dynamics", "controller"):
        if hasattr(a, name):
            record[name] = getattr(a, name)
    if isinstance(a, NoiseArgs):
        record["noise_std"] = a.noise_level()
    return record or None
