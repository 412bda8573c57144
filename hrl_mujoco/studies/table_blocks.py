"""Table I's published figures (hrl_mujoco/studies/table.py's results/table/cells.json): README's
headline and verdicts, docs/table-i.md's intervals, claims and decisions, docs/mpc.md's
tracker rows, docs/performance.md's cell wall times; and docs/table-i.md's ablations of the
differences from the paper (results/ablations).
"""

from __future__ import annotations

from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.eval.doc_blocks import markdown_table, number, span
from hrl_mujoco.eval.statistics import format_interval
from hrl_mujoco.eval.table_report import check_claims
from hrl_mujoco.studies.blocks import BlockSpec, Sources, dash, wrap

TABLE = "results/table/cells.json"

# Table I's rows as the paper names them; the ones it does not have are marked where shown.
METHOD_NAMES = {
    "ddqn-pid": "DDQN + PID", "hddqn": "hDDQN (direct control)", "slot-pid": "Slot-based + PID",
    "slot-direct": "Slot rule over the direct primitives", "hddqn-pid": "hDDQN + PID",
    "hddqn-pid-lstm": "hDDQN + PID + LSTM", "slot-mpc": "Slot-based + MPC",
    "hddqn-mpc-lstm": "hDDQN + MPC + LSTM",
}
NOT_IN_PAPER = {"slot-direct", "slot-mpc", "hddqn-mpc-lstm"}


def _table_rows(src: Sources) -> list[dict[str, Any]]:
    return src.json(TABLE)["rows"]


def _table_row(rows: list[dict[str, Any]], method: str, noise: bool) -> dict[str, Any]:
    row = next((r for r in rows if r["method"] == method and r["noise"] == noise), None)
    if row is None:
        raise UserError(f"report: {TABLE} has no row {method} noise={noise}")
    return row


def _with_paper(text: str, row: dict[str, Any], index: int) -> str:
    paper = row.get("paper")
    return text if not paper else f"{text} ({paper[index]:g})"


HEADLINE_ROWS = (("ddqn-pid", False), ("hddqn", False), ("slot-pid", False), ("slot-pid", True),
                 ("hddqn-pid", False), ("hddqn-pid", True), ("hddqn-pid-lstm", False),
                 ("hddqn-pid-lstm", True), ("hddqn-mpc-lstm", False))
INTERVAL_ROWS = (("ddqn-pid", False), ("hddqn", False), ("hddqn", True), ("slot-pid", False),
                 ("slot-pid", True), ("slot-direct", False), ("slot-direct", True),
                 ("hddqn-pid", False), ("hddqn-pid", True), ("hddqn-pid-lstm", False),
                 ("hddqn-pid-lstm", True), ("slot-mpc", False), ("slot-mpc", True),
                 ("hddqn-mpc-lstm", False), ("hddqn-mpc-lstm", True))


def table_i_headline(src: Sources) -> str:
    """README's Table I: the seeds' means, the paper's figure in brackets."""
    rows = _table_rows(src)
    out = []
    for method, noise in HEADLINE_ROWS:
        r = _table_row(rows, method, noise)
        out.append([METHOD_NAMES[method], "yes" if noise else "no",
                    _with_paper(number(r["success_rate"][0], 1), r, 3),
                    _with_paper(number(r["collision_rate"][0], 1), r, 2),
                    _with_paper(number(r["lane_invasion_rate"][0], 1), r, 1),
                    number(r["jerk_lat_rms"][0], 2)])
    return markdown_table(["Method", "Noise", "Success %", "Collision %", "Lane invasion %",
                           "Lat. jerk RMS m/s³"], out)


def _interval_table(src: Sources, which: tuple[tuple[str, bool], ...]) -> str:
    rows = _table_rows(src)
    out = []
    for method, noise in which:
        r = _table_row(rows, method, noise)
        name = METHOD_NAMES[method] + (" (not in the paper)" if method in NOT_IN_PAPER else "")
        out.append([name, "yes" if noise else "no", r["seeds"],
                    _with_paper(format_interval(r["success_rate"], 1), r, 3),
                    _with_paper(format_interval(r["collision_rate"], 1), r, 2),
                    _with_paper(format_interval(r["lane_invasion_rate"], 1), r, 1),
                    format_interval(r["jerk_lat_rms"], 2), format_interval(r["jerk_long_rms"], 2)])
    return markdown_table(["Method", "Noise", "Seeds", "Success", "Collision", "Lane invasion",
                           "Lat. jerk RMS m/s³", "Long. jerk RMS m/s³"], out)


def table_i_intervals(src: Sources) -> str:
    """docs/table-i.md's Table I: means with their 95% bootstrap intervals over seeds."""
    return _interval_table(src, INTERVAL_ROWS)


TRACKING_ROWS = (("slot-pid", False), ("slot-pid", True), ("slot-mpc", False), ("slot-mpc", True),
                 ("hddqn-pid-lstm", False), ("hddqn-pid-lstm", True),
                 ("hddqn-mpc-lstm", False), ("hddqn-mpc-lstm", True))


def table_i_tracking(src: Sources) -> str:
    """docs/mpc.md: Table I's rows that differ only in the tracker (PID or MPC)."""
    return _interval_table(src, TRACKING_ROWS)


def table_i_decisions(src: Sources) -> str:
    """docs/table-i.md: how often each method decides per episode, over its cells clean and
    noisy (the discount and the exploration rate are set per second of driving because of it)."""
    cells = src.json(TABLE)["cells"]
    out = []
    for method in METHOD_NAMES:
        mine = [c["metrics"] for c in cells if c["cell"]["method"] == method]
        if not mine:
            continue
        decisions = [m["mean_decisions"] for m in mine]
        step = [m["mean_episode_seconds"] / m["mean_decisions"] for m in mine]
        out.append([method, len(mine), span(decisions, 1), span(step, 2)])
    return markdown_table(["method", "cells", "decisions per episode (cell means)",
                           "simulated seconds per decision"], out)


def table_i_claims(src: Sources) -> str:
    """The paper's claims judged on the seed means by the bootstrap and Welch's t-test (as
    table.md)."""
    return markdown_table(["Claim", "Verdict", "Difference [95% interval], Welch's p"],
                          check_claims(_table_rows(src)))


def table_i_verdicts(src: Sources) -> str:
    """README's list of the paper's claims and their verdicts (the figures: table-i-claims)."""
    return markdown_table(["Claim", "Verdict"],
                          [(claim, verdict) for claim, verdict, _ in check_claims(_table_rows(src))])


def _cell_label(cell: dict[str, Any]) -> str:
    c = cell["cell"]
    return f"{c['method']} {'noisy' if c['noise'] else 'clean'} seed {c['seed']}"


def cell_wall_times(src: Sources) -> str:
    """docs/performance.md: each cell's wall time, the cells with partial records apart."""
    cells = src.json(TABLE)["cells"]
    resumed = [c for c in cells if c.get("training") and c["training"].get("resumed_from")]
    unrecorded = [c for c in cells if c.get("training")
                  and c["training"].get("resumed_from") is None]
    partial = {c["name"] for c in resumed + unrecorded}

    def times(method: str) -> list[float]:
        return [c["wall_seconds"] for c in cells
                if c["cell"]["method"] == method and c["name"] not in partial]

    def spans(methods: tuple[str, ...]) -> str:
        return " / ".join(dash(times(m), 0) for m in methods) + " s"

    direct = times("hddqn")
    rows = [["slot-pid / slot-mpc / slot-direct (evaluation only)",
             spans(("slot-pid", "slot-mpc", "slot-direct"))],
            ["hddqn-pid-lstm / hddqn-pid / ddqn-pid (2000 training episodes)",
             spans(("hddqn-pid-lstm", "hddqn-pid", "ddqn-pid"))],
            ["hddqn-mpc-lstm", span(times("hddqn-mpc-lstm"), 0) + " s"],
            ["hddqn (direct control)", f"{span(direct, 0)} s ({len(direct)} cells)"]]
    parts = []
    if resumed:
        parts.append(f"{len(resumed)} were resumed from a checkpoint and record only the last "
                     "part's time (" + ", ".join(f"{_cell_label(c)} from episode "
                                                 f"{c['training']['resumed_from']}"
                                                 for c in resumed) + ")")
    if unrecorded:
        parts.append(", ".join(_cell_label(c) for c in unrecorded)
                     + " have no training record (their cell times, "
                     + span([c["wall_seconds"] for c in unrecorded], 0)
                     + " s, are the evaluation's)")
    table = markdown_table(["cell", "wall time per cell"], rows)
    if not parts:
        return table + "\n\nEvery cell's record is whole: none was resumed."
    note = ("Some cells' records are partial, and the ranges above leave them out: "
            + "; ".join(parts) + ".")
    return table + "\n\n" + wrap(note)


# --- ablations of docs/table-i.md's differences from the paper --------------------------------

ABLATIONS = {
    "results/ablations/slot-pid_time_limit_40s.json": "slot-pid, time limit 40 s (ours)",
    "results/ablations/slot-pid_time_limit_25s.json": "slot-pid, time limit 25 s (the authors')",
    "results/ablations/hddqn_dqfd_pose_eval.json": "hddqn, DQfD and the pose (ours)",
    "results/ablations/hddqn_no_dqfd_eval.json": "hddqn, pose, no DQfD (plain replay)",
    "results/ablations/hddqn_no_pose_eval.json": "hddqn, DQfD, no pose (the 14 values)",
}


def ablations(src: Sources) -> str:
    """Each ablation's evaluation: rates and how its episodes ended."""
    rows = []
    for name, label in ABLATIONS.items():
        d = src.json(name)
        ends = ", ".join(f"{k} {v}" for k, v in sorted(d["terminations"].items(),
                                                         key=lambda kv: -kv[1]))
        rows.append([label, str(d["episodes"]), number(d["success_rate"], 1),
                     number(d["collision_rate"], 1), number(d["lane_invasion_rate"], 1), ends])
    return markdown_table(["run", "episodes", "success %", "collision %", "lane invasion %",
                           "endings"], rows)


BLOCKS: dict[str, BlockSpec] = {
    "table-i-headline": BlockSpec((TABLE,), table_i_headline),
    "table-i-intervals": BlockSpec((TABLE,), table_i_intervals),
    "table-i-tracking": BlockSpec((TABLE,), table_i_tracking),
    "table-i-decisions": BlockSpec((TABLE,), table_i_decisions),
    "table-i-claims": BlockSpec((TABLE,), table_i_claims),
    "table-i-verdicts": BlockSpec((TABLE,), table_i_verdicts),
    "cell-wall-times": BlockSpec((TABLE,), cell_wall_times),
    "ablations": BlockSpec(tuple(ABLATIONS), ablations),
}
