"""``hrl-mujoco report``: write (or with ``--check`` compare) the published tables from the
committed result files (hrl_mujoco/studies/report.py)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg


@dataclasses.dataclass
class ReportArgs:
    """Write the tables in README.md, docs/ and results/ from the committed result files."""

    check: bool = arg(False, "write nothing: exit 1 naming each block that differs from what "
                             "would be written, 0 when none does")
    root: str = arg(".", "the repository's folder")


def cmd_report(a: ReportArgs) -> int:
    from hrl_mujoco.studies.report import block_count, differences, write

    root = Path(a.root)
    if not root.is_dir():
        raise UserError(f"--root {root} is not a folder")
    if a.check:
        found = differences(root)
        for line in found:
            print(line)
        if found:
            print(f"report: {len(found)} of {block_count(root)} blocks differ; "
                  f"hrl-mujoco report writes them", file=sys.stderr)
            return 1
        print(f"report: all {block_count(root)} blocks equal their sources")
        return 0
    changed = write(root)
    print(f"report: {block_count(root)} blocks; rewrote {', '.join(changed) or 'nothing'}")
    return 0
