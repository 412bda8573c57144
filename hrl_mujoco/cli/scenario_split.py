"""``--split PART`` of ``train`` and ``evaluate``: a part of a folder's scenario files
(hrl_mujoco/envs/commonroad/split.py's seeded split by file name), with the split's flags."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.cli.scenario_files import scenario_paths
from hrl_mujoco.envs.commonroad.split import DEFAULT_FRACTIONS, DEFAULT_SEED, PARTS


@dataclasses.dataclass
class SplitArgs:
    """The split flags (with --scenario FOLDER)."""

    split: str | None = arg(None, f"with --scenario FOLDER: only the files of this part "
                                  f"({', '.join(PARTS)}) of the folder's seeded split by file "
                                  f"(docs/commonroad.md)")
    split_seed: int = arg(DEFAULT_SEED, "the split's seed")
    split_fractions: str = arg(",".join(f"{f:g}" for f in DEFAULT_FRACTIONS),
                               "the split's train,validation,test fractions (sum 1)")


def split_scenario(a: Any) -> tuple[list[str], dict[str, Any] | None]:
    """The scenario files ``a`` names (``--scenario``), or with ``--split`` those of its part
    of the folder, and the split's record (None without ``--split``); UserError for
    ``--split`` without one folder, an unknown part, bad fractions or a part left empty, and
    for the split's other flags without ``--split``."""
    defaults = {f.name: f.default for f in dataclasses.fields(SplitArgs)}
    if a.split is None:
        changed = [f"--{name.replace('_', '-')}" for name in ("split_seed", "split_fractions")
                   if getattr(a, name) != defaults[name]]
        if changed:
            raise UserError(f"{' and '.join(changed)} {'need' if len(changed) > 1 else 'needs'} "
                            f"--split PART ({', '.join(PARTS)})")
        return scenario_paths(a.scenario), None
    if a.split not in PARTS:
        raise UserError(f"--split {a.split!r} is not one of {', '.join(PARTS)}")
    paths = scenario_paths(a.scenario)
    if len(paths) != 1 or not Path(paths[0]).is_dir():
        raise UserError(f"--split needs --scenario FOLDER (one folder of scenario files), got "
                        f"--scenario {a.scenario}")
    from hrl_mujoco.envs.commonroad.split import check_fractions, split_folder

    try:
        fractions = check_fractions(a.split_fractions.split(","))
    except ValueError as exc:
        raise UserError(f"--split-fractions {a.split_fractions}: {exc}") from None
    try:
        split = split_folder(paths[0], a.split_seed, fractions)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    return [str(p) for p in split.files(a.split)], split.record(a.split)
