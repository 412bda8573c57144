"""Table I's blocks (hrl_mujoco/studies/table_blocks.py)."""

import json

from hrl_mujoco.studies.blocks import Sources
from hrl_mujoco.studies.table_blocks import TABLE, table_i_decisions


def test_decisions_per_episode_span_each_methods_cells(tmp_path):
    def cell(method, decisions, seconds):
        return {"cell": {"method": method}, "metrics": {"mean_decisions": decisions,
                                                        "mean_episode_seconds": seconds}}
    (tmp_path / TABLE).parent.mkdir(parents=True)
    (tmp_path / TABLE).write_text(json.dumps({"cells": [
        cell("ddqn-pid", 6.0, 24.0), cell("ddqn-pid", 8.0, 24.0), cell("hddqn", 50.0, 25.0)]}))
    lines = table_i_decisions(Sources(tmp_path)).split("\n")
    assert lines[2:] == ["| ddqn-pid | 2 | 6.0 to 8.0 | 3.00 to 4.00 |",
                         "| hddqn | 1 | 50.0 | 0.50 |"]
