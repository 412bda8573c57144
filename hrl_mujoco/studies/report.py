"""``hrl-mujoco report``: the tables of figures in README.md, docs/ and results/ written from the
committed result files.

Each generated block of a markdown file sits between ``<!-- report: NAME from SOURCES -->`` and
``<!-- /report -->`` (eval/doc_blocks.py); NAME is a key of BLOCKS below, whose function reads
the block's source files (paths relative to the repository root) and returns its text. The
prose around the blocks is not touched. ``check`` compares the committed text with what
``write`` would give, block by block, and writes nothing.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import write_text
from hrl_mujoco.eval.doc_blocks import (
    Block,
    BlockError,
    begin_marker,
    find_blocks,
    first_difference,
    markdown_table,
    number,
    replace_blocks,
    span,
)
from hrl_mujoco.eval.statistics import format_interval, judge
from hrl_mujoco.eval.table_report import check_claims

# The markdown files that may hold blocks, as globs under the repository root.
DOCUMENTS = ("README.md", "docs/*.md", "results/**/*.md", "benchmarks/**/*.md")

TABLE = "results/table/cells.json"
SCENARIOS = "results/scenarios/cells.json"
NO_ASSISTS = "results/scenarios/icy_no_assists/cells.json"
TRANSFER_BY_PRESET = {p: f"results/transfer/{p}/cells.json" for p in ("dense", "icy")}
TRANSFER = tuple(TRANSFER_BY_PRESET.values())
MPC = ("results/mpc/slot-pid.json", "results/mpc/slot-mpc.json")
BENCH_PAIR = ("results/mpc/bench.json", "results/mpc/bench_sample_period_0.05.json")
BENCH_RUNS = tuple(f"results/mpc/bench_machine_b/run{k}.json" for k in range(1, 7))
PIPELINE = "results/pipeline/summary.json"
PIPELINE_RULE = "results/pipeline/eval_slot_pid.json"

# Table I's rows as the paper names them; the ones it does not have are marked where shown.
METHOD_NAMES = {
    "ddqn-pid": "DDQN + PID", "hddqn": "hDDQN (direct control)", "slot-pid": "Slot-based + PID",
    "slot-direct": "Slot rule over the direct primitives", "hddqn-pid": "hDDQN + PID",
    "hddqn-pid-lstm": "hDDQN + PID + LSTM", "slot-mpc": "Slot-based + MPC",
    "hddqn-mpc-lstm": "hDDQN + MPC + LSTM",
}
NOT_IN_PAPER = {"slot-direct", "slot-mpc", "hddqn-mpc-lstm"}
MODELS = ("mujoco", "single_track", "kinematic")


class Sources:
    """The committed files a block reads, by path relative to the root (JSON, read once)."""

    def __init__(self, root: Path) -> None:
        self.root, self._read = root, {}

    def _text(self, name: str) -> str:
        path = self.root / name
        if not path.is_file():
            raise UserError(f"report: {name} is missing (a block's source)")
        return path.read_text()

    def json(self, name: str) -> Any:
        if name not in self._read:
            self._read[name] = _nan_for_null(json.loads(self._text(name)))
        return self._read[name]

    def csv(self, name: str) -> list[dict[str, str]]:
        """A CSV file's rows as {column: text}."""
        if name not in self._read:
            self._read[name] = list(csv.DictReader(io.StringIO(self._text(name))))
        return self._read[name]


def _nan_for_null(value: Any) -> Any:
    """JSON's null back to NaN inside figure lists (the writers turned NaN into null)."""
    if isinstance(value, dict):
        return {k: _nan_for_null(v) for k, v in value.items()}
    if isinstance(value, list):
        return [math.nan if v is None else _nan_for_null(v) for v in value]
    return value


@dataclass(frozen=True)
class BlockSpec:
    sources: tuple[str, ...]
    make: Callable[[Sources], str]


# --- Table I ----------------------------------------------------------------------------------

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


# --- the main job -----------------------------------------------------------------------------

def pipeline_closing(src: Sources) -> str:
    """README: what ``hrl-mujoco pipeline`` printed at its end, as an indented code block, then
    how long it took and on what."""
    from hrl_mujoco.studies.pipeline import pipeline_report

    summary = src.json(PIPELINE)
    out = Path(summary["files"]["summary"]).parent.as_posix()
    printed = "\n".join("    " + line for line in pipeline_report(summary, out).split("\n"))
    return printed + "\n\n" + _pipeline_time(summary)


def _pipeline_time(summary: dict[str, Any]) -> str:
    record = summary["provenance"]
    machine = record["machine"]
    arch = next((a for a in ("x86_64", "aarch64", "arm64", "AMD64") if a in machine["platform"]),
                machine["platform"])
    return _wrap(f"({summary['wall_seconds']:.0f} s, {record['cpu_seconds']:.0f} s of them CPU "
                 f"time, on a {machine['cpu_count']}-core {arch} machine ({machine['simd']}) "
                 f"with a 1-minute load of {machine['load_average_1min']['start']:g} at the "
                 f"start; `{PIPELINE}`.) Run again into the same folder, it reuses the trained "
                 "agent and says so.")


def evaluate_example(src: Sources) -> str:
    """README: the line ``hrl-mujoco evaluate --episodes 200`` prints, from the slot rule's
    evaluation in the main job (the same policy, seeds and scenario)."""
    from hrl_mujoco.studies.summaries import evaluate_line, summary_line

    return "    " + evaluate_line(summary_line(src.json(PIPELINE_RULE)))


# --- scenarios and transfer -----------------------------------------------------------------

def _transfer_row(rows: list[dict[str, Any]], method: str, scenario: str, trained_on: str,
                  evaluated_on: str, where: str) -> dict[str, Any]:
    row = next((r for r in rows if (r["method"], r["scenario"], r["trained_on"],
                                    r["evaluated_on"]) == (method, scenario, trained_on,
                                                           evaluated_on)), None)
    if row is None:
        raise UserError(f"report: {where} has no row {method} {scenario} trained on "
                        f"{trained_on}, evaluated on {evaluated_on}")
    return row


def _rule_success(src: Sources, name: str, scenario: str, interval: bool) -> list[str]:
    rows = src.json(name)["rows"]
    return [format_interval(r["success_rate"], 1) if interval else number(r["success_rate"][0], 1)
            for r in (_transfer_row(rows, "slot-pid", scenario, "-", m, name) for m in MODELS)]


def _terminations(src: Sources, name: str, scenario: str, model: str) -> tuple[dict[str, int], int]:
    counts: dict[str, int] = {}
    for unit in src.json(name)["units"]:
        if unit["unit"]["scenario"] == scenario and unit["unit"]["method"] == "slot-pid":
            for end, n in unit["evaluations"][model]["terminations"].items():
                counts[end] = counts.get(end, 0) + n
    return counts, sum(counts.values())


def scenarios_headline(src: Sources) -> str:
    """README: the slot rule on `dense` and `icy`, with and without the assists."""
    counts, total = _terminations(src, NO_ASSISTS, "icy", "mujoco")
    lost = counts.get("loss_of_control", 0)
    how = f"in all {total}" if lost == total else f"in {lost} of {total}"
    rows = [["`dense` (IDM platoon)", "default", " / ".join(_rule_success(src, SCENARIOS, "dense",
                                                                        False))],
            ["`icy` (mu 0.2, 50 km/h)", "default", " / ".join(_rule_success(src, SCENARIOS, "icy",
                                                                          False))],
            ["`icy`", "no traction or stability control",
             " / ".join(_rule_success(src, NO_ASSISTS, "icy", False))
             + f" (MuJoCo: loss of control {how})"]]
    return markdown_table(["preset", "car", "success on MuJoCo / single-track / kinematic %"], rows)


def scenarios_rule(src: Sources) -> str:
    """docs/scenarios.md: the slot rule on each preset and model, with intervals."""
    rows = [[f"`{p}`", *_rule_success(src, SCENARIOS, p, True)]
            for p in ("paper", "dense", "urban50", "wet", "icy")]
    rows.append(["`icy`, no traction or stability control", *_rule_success(src, NO_ASSISTS, "icy",
                                                                            True)])
    return markdown_table(["preset", "MuJoCo", "single-track", "kinematic"], rows)


def transfer_trained(src: Sources) -> str:
    """docs/scenarios.md: hddqn-pid-lstm trained per preset and model, scored on every model."""
    out = []
    for scenario, name in TRANSFER_BY_PRESET.items():
        rows = src.json(name)["rows"]
        for method, trained in (("slot-pid", "-"), ("hddqn-pid-lstm", "mujoco"),
                                ("hddqn-pid-lstm", "kinematic")):
            got = [_transfer_row(rows, method, scenario, trained, m, name) for m in MODELS]
            out.append([f"`{scenario}`", method, "(rule)" if trained == "-" else trained,
                        " / ".join(format_interval(r["success_rate"], 1) for r in got),
                        format_interval(got[0]["lane_invasion_rate"], 1),
                        " / ".join(number(r["jerk_lat_rms"][0], 2) for r in got)])
    return markdown_table(["preset", "method", "trained on", "success on MuJoCo / ST / KS",
                           "lane invasion on MuJoCo",
                           "lat. jerk RMS on MuJoCo / ST / KS, m/s³"], out)


# (preset, what is compared, A as (method, trained on, evaluated on), B likewise, metric,
# decimals): the transfer study's differences that docs/scenarios.md's prose rests on.
TRANSFER_COMPARISONS = (
    ("dense", "trained on KS minus trained on MuJoCo, on MuJoCo",
     ("hddqn-pid-lstm", "kinematic", "mujoco"), ("hddqn-pid-lstm", "mujoco", "mujoco"),
     "success_rate", 1),
    ("dense", "trained on KS minus trained on MuJoCo, on MuJoCo",
     ("hddqn-pid-lstm", "kinematic", "mujoco"), ("hddqn-pid-lstm", "mujoco", "mujoco"),
     "jerk_lat_rms", 2),
    ("dense", "the MuJoCo-trained agent minus the rule, on MuJoCo",
     ("hddqn-pid-lstm", "mujoco", "mujoco"), ("slot-pid", "-", "mujoco"), "success_rate", 1),
    ("icy", "trained on KS minus trained on MuJoCo, on MuJoCo",
     ("hddqn-pid-lstm", "kinematic", "mujoco"), ("hddqn-pid-lstm", "mujoco", "mujoco"),
     "jerk_lat_rms", 2),
    ("icy", "the rule on KS minus on MuJoCo",
     ("slot-pid", "-", "kinematic"), ("slot-pid", "-", "mujoco"), "jerk_lat_rms", 2),
)
METRIC_NAMES = {"success_rate": "success %", "jerk_lat_rms": "lat. jerk RMS m/s³"}


def transfer_comparisons(src: Sources) -> str:
    """docs/scenarios.md: the transfer study's differences judged on the seed means by the
    bootstrap and Welch's t-test, as Table I's claims are."""
    rows = []
    for scenario, what, a, b, metric, decimals in TRANSFER_COMPARISONS:
        name = TRANSFER_BY_PRESET[scenario]
        values = [_transfer_row(src.json(name)["rows"], m, scenario, t, e, name)["values"][metric]
                  for m, t, e in (a, b)]
        j = judge(*values)
        mean, lo, hi = j.difference
        p = "p < 0.001" if j.welch_p < 0.001 else f"{j.welch_p:.3f}"
        rows.append([f"`{scenario}`", f"{a[0]}: {what}", METRIC_NAMES[metric],
                     f"{mean:+.{decimals}f} [{lo:+.{decimals}f}, {hi:+.{decimals}f}]", p,
                     j.verdict, str(j.seeds_needed) if j.seeds_needed else ""])
    return markdown_table(["preset", "comparison", "metric", "difference [95%]", "Welch p",
                           "verdict (bootstrap and Welch)", "seeds per row to decide"], rows)


# --- MPC and performance ----------------------------------------------------------------------

def mpc_tracking(src: Sources) -> str:
    """docs/mpc.md: the slot rule's 200 episodes with each tracker."""
    from hrl_mujoco.envs.config import ScenarioConfig

    pid, mpc = (src.json(n) for n in MPC)
    limits = ScenarioConfig().mpc  # the limits the violations count (eval/tracking.py)
    words = {"violations_jerk": f"jerk over {limits.jerk_max:g} m/s³",
             "violations_steer": "steer past its limit",
             "violations_steer_rate": f"steer rate over {limits.steer_rate_max:g} rad/s",
             "violations_accel": "acceleration outside its limits"}

    def column(m: dict[str, Any], fallbacks: str) -> list[str]:
        viol = m["violations"]
        over = [words[k] for k in words if m.get(k)]
        why = f" ({', '.join(over)})" if viol and over else ""
        return [f"{m['success_rate']:g} / {m['collision_rate']:g} %",
                f"{100 * m['lateral_rms_follow_m']:.2g} / {100 * m['lateral_rms_change_m']:.3g} cm",
                f"{m['jerk_lat_rms']:.2f} / {m['jerk_long_rms']:.2f} m/s³",
                f"{viol}{why} / {fallbacks}"]

    rows = zip(["success / collision", "lateral RMS, lane following / lane changes",
                "lateral / longitudinal jerk RMS", "control periods past the limits / fallbacks"],
               column(pid, "-"), column(mpc, str(mpc["mpc_fallbacks"])))
    return markdown_table(["", "PID (tuned)", "MPC"], [list(r) for r in rows])


def mpc_headline(src: Sources) -> str:
    """README: the MPC against PID in a sentence, from the same files as docs/mpc.md."""
    pid, mpc = (src.json(n) for n in MPC)

    def cm(m: dict[str, Any]) -> str:
        return (f"{100 * m['lateral_rms_follow_m']:.2g} / "
                f"{100 * m['lateral_rms_change_m']:.3g} cm")

    return _wrap(
        "MPC against PID tracking, the slot rule over the same 200 episodes "
        "(`results/mpc/report.md`, docs/mpc.md): lateral RMS error "
        f"{cm(mpc)} (lane following / lane changes) against {cm(pid)}, lateral jerk RMS "
        f"{mpc['jerk_lat_rms']:.2f} against {pid['jerk_lat_rms']:.2f} m/s³, at "
        f"{span(_runs(src, BENCH_RUNS, 'mpc_realtime_factor'), 0, suffix='x')} real time "
        f"against the PID env's {span(_runs(src, BENCH_RUNS, 'realtime_factor'), 0, suffix='x')}"
        " in the same runs (docs/performance.md).")


def _runs(src: Sources, names: tuple[str, ...], key: str) -> list[float]:
    return [src.json(n)[key] for n in names]


def realtime_factors(src: Sources) -> str:
    """docs/performance.md: the real-time figures of the committed bench files."""
    every = BENCH_PAIR + BENCH_RUNS
    pair = _runs(src, BENCH_PAIR, "realtime_factor")
    rows = [
        ["env with the slot policy (`realtime_factor`)",
         (f"{pair[0]:.0f}x (bench.json) and {pair[1]:.0f}x (bench_sample_period_0.05.json); "
          f"{span(_runs(src, BENCH_RUNS, 'realtime_factor'), 0, suffix='x')} (the six runs)")],
        ["the same model stepped bare (`raw_mj_step_realtime_factor`)",
         span(_runs(src, every, "raw_mj_step_realtime_factor"), 0, suffix="x")],
        ["env over bare `mj_step`, same run (`env_over_raw`)",
         span(_runs(src, every, "env_over_raw"), 2)],
        ["env over highway-env (2 lanes, 3 other cars, 30 Hz), same run",
         span(_runs(src, every, "env_over_highway_env"), 1, suffix="x")],
        ["CommonRoad single-track / kinematic model over the MuJoCo env, same run",
         span(_runs(src, every, "single_track_over_mujoco"), 2, suffix="x") + " / "
         + span(_runs(src, every, "kinematic_over_mujoco"), 2, suffix="x")],
        ["env with the MPC tracker (`mpc_realtime_factor`)",
         (f"{src.json(BENCH_PAIR[0])['mpc_realtime_factor']:.1f}x (bench.json); "
          f"{span(_runs(src, BENCH_RUNS, 'mpc_realtime_factor'), 0, suffix='x')} (the six runs); "
          f"{src.json(BENCH_PAIR[1])['mpc_realtime_factor']:.1f}x with a 0.05 s MPC sample "
          f"period")],
        ["MPC solve time, the six runs",
         (f"p50 {span(_runs(src, BENCH_RUNS, 'mpc_solve_cpu_ms_p50'), 2)} ms, p99 "
          f"{span(_runs(src, BENCH_RUNS, 'mpc_solve_cpu_ms_p99'), 2)} ms CPU time, largest "
          f"{span(_runs(src, BENCH_RUNS, 'mpc_solve_cpu_ms_max'), 2)} ms")],
    ]
    return markdown_table(["what", "figure"], rows)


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
        return " / ".join(_dash(times(m), 0) for m in methods) + " s"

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
    return table + "\n\n" + _wrap(note)


def _wrap(text: str, width: int = 96) -> str:
    """Prose in lines of at most ``width`` characters."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width, break_on_hyphens=False))


MPC_RUNS = (*MPC, "results/mpc/slot-mpc_sample_period_0.05.json")


def mpc_comparison(src: Sources) -> str:
    """results/mpc/report.md: PID and the MPC at two sample periods over the same episodes."""
    runs = [src.json(n) for n in MPC_RUNS]
    dash = "–"

    def row(title: str, figure: Callable[[dict[str, Any]], str], mpc_only: bool = False) -> list:
        return [title, *(dash if mpc_only and k == 0 else figure(m) for k, m in enumerate(runs))]

    def cm(key: str) -> Callable[[dict[str, Any]], str]:
        return lambda m: f"{100 * m[key]:.2f}"

    def fixed(key: str, decimals: int) -> Callable[[dict[str, Any]], str]:
        return lambda m: f"{m[key]:.{decimals}f}"

    def count(key: str) -> Callable[[dict[str, Any]], str]:
        return lambda m: str(m[key])

    rows = [row("success %", fixed("success_rate", 1)),
            row("collision %", fixed("collision_rate", 1)),
            row("lane invasion %", fixed("lane_invasion_rate", 1)),
            row("lateral RMS, lane following [cm]", cm("lateral_rms_follow_m")),
            row("lateral RMS, lane changes [cm]", cm("lateral_rms_change_m")),
            row("... sharp (10 m, 13 km/h) [cm]", cm("lateral_rms_change_sharp_m")),
            row("... normal (12 m, 15 km/h) [cm]", cm("lateral_rms_change_normal_m")),
            row("... wide (14 m, 17 km/h) [cm]", cm("lateral_rms_change_wide_m")),
            row("largest lateral error [cm]", cm("lateral_max_m")),
            row("lateral jerk RMS [m/s³]", fixed("jerk_lat_rms", 3)),
            row("longitudinal jerk RMS [m/s³]", fixed("jerk_long_rms", 3)),
            row("lateral accel p95 [m/s²]", fixed("accel_lat_p95", 2)),
            row("comfort fraction", fixed("comfort_fraction", 3)),
            row("steer > limit (periods)", count("violations_steer")),
            row("steer rate > 3 rad/s", count("violations_steer_rate")),
            row("accel outside [-3.5, 2] m/s²", count("violations_accel")),
            row("jerk beyond ±4 m/s³", count("violations_jerk")),
            row("MPC fallbacks", count("mpc_fallbacks"), True),
            row("MPC solves", count("mpc_solves"), True),
            *(row(f"solve {clock} {q} [ms]", fixed(f"mpc_solve_{key}ms_{q}", 2), True)
              for clock, key in (("CPU", "cpu_"), ("wall", "")) for q in ("p50", "p99", "max")),
            row("mean episode [s]", fixed("mean_episode_seconds", 1)),
            row("wall time, 200 episodes [s]", fixed("wall_seconds", 0))]
    return markdown_table(["figure", "PID (tuned)", "MPC, 0.1 s (default)", "MPC, 0.05 s"], rows)


def mpc_targets(src: Sources) -> str:
    """results/mpc/report.md: the MPC's targets against the PID over the same 200 episodes,
    each judged from the files."""
    pid, mpc, fine = (src.json(n) for n in MPC_RUNS)

    def at_most(title: str, key: str, scale: float, unit: str, decimals: int) -> str:
        ours, theirs = mpc[key] * scale, pid[key] * scale
        return (f"- {title} at most the PID's: {ours:.{decimals}f} against "
                f"{theirs:.{decimals}f} {unit}, {_meets(ours, theirs, at_least=False)}")

    violations = sum(mpc[f"violations_{k}"] for k in ("steer", "steer_rate", "accel", "jerk"))
    lines = [at_most("lateral RMS in lane following", "lateral_rms_follow_m", 100, "cm", 2),
             *(at_most(f"lateral RMS in the {kind} lane change", f"lateral_rms_change_{kind}_m",
                       100, "cm", 2) for kind in ("sharp", "normal", "wide")),
             at_most("lateral jerk RMS", "jerk_lat_rms", 1, "m/s³", 3),
             at_most("longitudinal jerk RMS", "jerk_long_rms", 1, "m/s³", 3),
             (f"- no limit violated: {violations} control periods past a limit, "
             f"{_meets(violations, 0, at_least=False)} (the PID's car: "
             f"{pid['violations_jerk']} periods of jerk beyond 4 m/s³, a limit it was not "
             f"built to keep)"),
             (f"- no fallback: {mpc['mpc_fallbacks']} of {mpc['mpc_solves']} solves, "
             f"{_meets(mpc['mpc_fallbacks'], 0, at_least=False)}"),
             (f"- with a 0.05 s sample period: lateral RMS {100 * fine['lateral_rms_follow_m']:.2f}"
             f" / {100 * fine['lateral_rms_change_m']:.2f} cm (following / lane changes), "
             f"jerk RMS {fine['jerk_lat_rms']:.2f} / {fine['jerk_long_rms']:.2f} m/s³ "
             f"(lateral / longitudinal)")]
    return "\n".join(lines)


SOLVE_TIMES = "results/mpc/solve_times.json"
SOLVE_BUDGET_MS = 2.0  # the target: a solve's p99 within 2 ms on one core


def mpc_solve_times(src: Sources) -> str:
    """results/mpc/report.md: benchmarks/mpc_solve_times.py's percentiles and the target."""
    t = src.json(SOLVE_TIMES)
    over = round(t["share_over_budget_cpu"] * t["solves"])
    text = (f"{t['episodes']} slot-mpc episodes, {t['solves']:,} solves (a solve: reference, "
            f"condensing and both QPs of one sample period), {t['fallbacks']} fallbacks. CPU "
            f"time p50 {t['mpc_solve_cpu_ms_p50']:.2f} ms, p99 {t['mpc_solve_cpu_ms_p99']:.2f} "
            f"ms, max {t['mpc_solve_cpu_ms_max']:.2f} ms ({over} of the solves over "
            f"{SOLVE_BUDGET_MS:g} ms); wall time p50 {t['mpc_solve_ms_p50']:.2f} ms, p99 "
            f"{t['mpc_solve_ms_p99']:.2f} ms, max {t['mpc_solve_ms_max']:.2f} ms. Target p99 <= "
            f"{SOLVE_BUDGET_MS:g} ms on one core (CPU time): "
            f"{_meets(t['mpc_solve_cpu_ms_p99'], SOLVE_BUDGET_MS, at_least=False)}.")
    return _wrap(text) + "\n\n" + _made_by(src, SOLVE_TIMES)


MPC_NOISE = ("results/mpc/slot-pid_noise.json", "results/mpc/slot-mpc_noise.json",
             "results/mpc/outcome_split_slot-pid_noise.json",
             "results/mpc/outcome_split_slot-mpc_noise.json")


def mpc_noise(src: Sources) -> str:
    """results/mpc/report.md: PID and MPC under observation noise, the successful episodes'
    smoothness apart (benchmarks/outcome_split.py), and the two success rates compared."""
    from scipy import stats

    pid, mpc, pid_split, mpc_split = (src.json(n) for n in MPC_NOISE)

    def pair(figure: Callable[[dict[str, Any]], str]) -> list[str]:
        return [figure(pid), figure(mpc)]

    def split(key: str, outcome: str, fmt: str) -> list[str]:
        return [format(d[outcome][key], fmt) for d in (pid_split, mpc_split)]

    rows = [["success %", *pair(lambda m: f"{m['success_rate']:.1f}")],
            ["collision %", *pair(lambda m: f"{m['collision_rate']:.1f}")],
            ["lateral RMS, lane following / lane changes [cm]",
             *pair(lambda m: f"{100 * m['lateral_rms_follow_m']:.2f} / "
                             f"{100 * m['lateral_rms_change_m']:.2f}")],
            ["lateral jerk RMS, all episodes [m/s³]", *pair(lambda m: f"{m['jerk_lat_rms']:.2f}")],
            ["longitudinal jerk RMS, all episodes [m/s³]",
             *pair(lambda m: f"{m['jerk_long_rms']:.2f}")],
            ["lateral jerk RMS, successful episodes [m/s³]", *split("jerk_lat_rms", "success", ".2f")],
            ["longitudinal jerk RMS, successful episodes [m/s³]",
             *split("jerk_long_rms", "success", ".2f")],
            ["longitudinal jerk RMS, the other episodes [m/s³]",
             *split("jerk_long_rms", "other", ".1f")],
            ["jerk beyond 4 m/s³, successful / other episodes (periods)",
             *[f"{d['success']['violations_jerk']} / {d['other']['violations_jerk']}"
               for d in (pid_split, mpc_split)]],
            ["accel outside the limits, successful / other episodes (periods)",
             *[f"{d['success']['violations_accel']} / {d['other']['violations_accel']}"
               for d in (pid_split, mpc_split)]],
            ["MPC fallbacks", "-", str(mpc["mpc_fallbacks"])]]
    n1, n2 = pid["episodes"], mpc["episodes"]
    k1, k2 = (round(m["success_rate"] * m["episodes"] / 100.0) for m in (pid, mpc))
    pooled = (k1 + k2) / (n1 + n2)
    z = (k1 / n1 - k2 / n2) / math.sqrt(pooled * (1.0 - pooled) * (1.0 / n1 + 1.0 / n2))
    p = 2.0 * stats.norm.sf(abs(z))
    others = ", ".join(f"{d['policy']} {d['other']['episodes']}" for d in (pid_split, mpc_split))
    text = (f"Success, PID against MPC: {k1} of {n1} against {k2} of {n2} episodes, two "
            f"proportions z = {z:.2f}, p = {p:.2f}. The other episodes ({others}) are "
            f"{', '.join(sorted(set(mpc['terminations']) - {'success'}))} "
            f"(`terminations` of the MPC's file).")
    return (markdown_table(["figure", "PID", "MPC"], rows) + "\n\n" + _wrap(text))


def mpc_bench_runs(src: Sources) -> str:
    """results/mpc/report.md: the six bench runs, PID and MPC env beside bare mj_step."""
    rows = []
    for name in BENCH_RUNS:
        b = src.json(name)
        rows.append([f"`{name.removeprefix('results/mpc/')}`",
                     f"{b['raw_mj_step_realtime_factor']:.0f}x", f"{b['realtime_factor']:.0f}x",
                     f"{b['mpc_realtime_factor']:.1f}x",
                     f"{b['mpc_realtime_factor'] / b['raw_mj_step_realtime_factor']:.2f}",
                     f"{b['mpc_over_pid']:.2f}",
                     f"{b['mpc_solve_ms_p50']:.2f} / {b['mpc_solve_ms_p99']:.2f} ms"])
    return markdown_table(["run", "bare mj_step", "PID env", "MPC env", "MPC / bare",
                           "MPC / PID", "solve p50 / p99 wall"], rows)


# --- PID tuning on every vehicle --------------------------------------------------------------

PID_VEHICLES = ("default", "ford_escort", "bmw_320i", "vw_vanagon", "heavy_fwd")
PID_REPORTS = tuple(f"results/pid/vehicles/{v}/report.json" for v in PID_VEHICLES)
PID_EVALS = tuple(f"results/pid/vehicles/eval/{v}_{s}_{g}_gains.json" for v in PID_VEHICLES
                  for s in ("paper", "urban50") for g in ("own", "default")
                  if not (v == "default" and g == "default"))
HEADING_SETTLING_FLOOR_S = 2.0  # the heading spec without a rate limit (tuning_plan.py)


def _dash(values: list[float], decimals: int) -> str:
    return span(values, decimals, joiner="-")


def pid_tuning(src: Sources) -> str:
    """results/pid/vehicles/README.md: what tune-pid identified, designed and checked."""
    out = []
    for vehicle, name in zip(PID_VEHICLES, PID_REPORTS):
        r = src.json(name)
        speed, steering = r["identification"]["speed"], r["identification"]["steering"]
        limits, valid = r.get("derived_limits") or {}, r["validation"]
        step, heading = valid["speed_step"], valid["heading_step"]
        spec = limits.get("heading_settling_spec_s", HEADING_SETTLING_FLOOR_S)
        changes = {c["choice"]: c for c in valid["lane_change"]}
        minimum = limits.get("lane_change_minimum_distance_m")
        out.append([
            vehicle, f"{sum(r['checks'].values())} of {len(r['checks'])}",
            span([p["K"] / p["tau"] for p in speed], 2), span([p["tau"] for p in speed], 0),
            span([p["L"] for p in steering], 3),
            (f"{_dash([1000 * p['tau'] for p in steering], 0)} + "
             f"{_dash([1000 * p['theta'] for p in steering], 0)}"),
            f"{step['overshoot_pct']:.2f}% / {step['settling_time_s']:.2f} s",
            " / ".join(f"{h['settling_time_s']:.2f}" for h in heading) + f" ({spec:.2f})",
            f"{limits.get('lateral_back_off', 1.0):.3f}",
            " / ".join(f"{changes[c]['lateral_overshoot_m']:.3f}"
                       for c in ("sharp", "normal", "wide")),
            " / ".join(f"{minimum[c]:.1f}" for c in ("sharp", "normal", "wide"))
            if minimum else "no rate limit"])
    return markdown_table([
        "vehicle", "checks met", "K/tau [m/s^2 per pedal]", "tau [s]", "L [m]",
        "steering lag + dead time [ms]", "speed step overshoot / settling",
        "heading settling at 2 / 4.7 m/s [s] (spec)", "lateral back-off",
        "lane-change overshoot sharp / normal / wide [m]",
        "minimum lane-change distance at the rate limit [m] (planned 10 / 12 / 14)"], out)


def pid_slot_rule(src: Sources) -> str:
    """results/pid/vehicles/README.md: the slot rule with each vehicle's own gains and the
    default car's."""
    out = []
    for name in PID_EVALS:
        m = src.json(name)
        vehicle, scenario = Path(name).stem.split("_gains")[0].rsplit("_", 2)[:2]
        out.append([vehicle, scenario, m["gains_file"], m["episodes"],
                    f"{m['success_rate']:.1f}", f"{m['collision_rate']:.1f}",
                    f"{m['lane_invasion_rate']:.1f}", m["terminations"].get("off_road", 0),
                    f"{m['total_average_reward']:.1f}", f"{m['lateral_max_m']:.3f}",
                    f"{m['lateral_rms_follow_m']:.3f}", f"{m['jerk_lat_p95']:.2f}",
                    m["violations"]])
    return markdown_table([
        "vehicle", "scenario", "gains", "episodes", "success %", "collision %",
        "lane invasion %", "off road", "average reward", "lateral max [m]",
        "lateral RMS following [m]", "lateral jerk p95 [m/s^3]", "comfort violations"], out)


# --- vehicle checks ---------------------------------------------------------------------------

VEHICLE_REPORTS = ("results/vehicle/default/report.json", "results/vehicle/bmw_320i/report.json")
BRAKE_MUS = (1.0, 0.5, 0.2)


def _braking(r: dict[str, Any], v0: float) -> list[dict[str, Any]]:
    runs = {(b["mu"], b["v0_m_s"]): b for b in r["braking"]}
    return [runs[(mu, v0)] for mu in BRAKE_MUS]


def _vehicle_column(r: dict[str, Any]) -> list[str]:
    steps = r["step_steer"]
    turn, power, step = r["braking_in_turn"], r["power_on_in_turn"], r["friction_step"]
    accel = next(iter(r["acceleration"].values()))
    mb_accel = (f"MB diverges at {accel['multi_body_diverged_at_s']:.1f} s"
                if accel.get("multi_body_diverged_at_s") is not None
                else f"MB {accel['multi_body_seconds_1_m_s_to_50_kmh']:.2f}")
    mb_step, no_tc = step["multi_body_no_assists"], power["no_traction_control"]

    def no_abs(v0: float) -> str:
        return " / ".join(f"{b['no_abs']['distance_over_limit']:.3f} "
                          f"({b['multi_body_no_abs']['distance_over_limit']:.3f})"
                          for b in _braking(r, v0))

    return [
        " / ".join(f"{s['steady_ratio']:.3f}" for s in steps),
        " / ".join(f"{s['t90_ratio']:.2f}" for s in steps),
        " / ".join(f"{b['abs']['distance_over_limit']:.3f}" for b in _braking(r, 15.0)),
        " / ".join(f"{b['abs']['distance_over_limit']:.3f}" for b in _braking(r, 25.0)),
        no_abs(15.0), no_abs(25.0),
        " / ".join(f"{b['abs']['mfdd_mu_g']:.3f}" for b in _braking(r, 15.0)),
        (f"{turn['abs']['circle_heading_share']:.2f} / {turn['no_abs']['circle_heading_share']:.2f}"
         f" ({turn['multi_body_no_abs']['circle_heading_share']:.2f})"),
        (f"{no_tc['time_to_yaw_0.5_rad_s']:.2f} s "
         f"({power['multi_body_no_traction_control']['time_to_yaw_0.5_rad_s']:.2f} s); "
         f"{power['traction_control']['time_to_yaw_0.5_rad_s']:.2f} s"),
        (f"{step['no_assists']['path_deviation_m']:.3f} m ({mb_step['path_deviation_m']:.3f}), "
         f"{step['no_assists']['offset_from_dry_at_end_m']:+.3f} m "
         f"({mb_step['offset_from_dry_at_end_m']:+.3f})"),
        f"{accel['mujoco_seconds_1_m_s_to_50_kmh']:.2f} ({mb_accel})",
        f"{sum(r['checks'].values())} of {len(r['checks'])}",
    ]


def vehicle_checks(src: Sources) -> str:
    """docs/vehicle-dynamics.md: vehicle-check's figures for the default car and the BMW."""
    titles = [
        "steady yaw rate after a step steer, 8 / 15 / 25 m/s (ST = 1)",
        "yaw-rate rise time t90, 8 / 15 / 25 m/s (ST = 1)",
        "full brake with ABS from 15 m/s, distance over the friction limit, mu 1 / 0.5 / 0.2",
        "... from 25 m/s",
        "full brake without ABS from 15 m/s, same (MB's in brackets)",
        "... from 25 m/s",
        "mean fully developed deceleration with ABS from 15 m/s, mu 1 / 0.5 / 0.2 (mu g = 1)",
        ("braking in a turn (15 m/s, 57 m circle, mu 1): heading turned from pedal to stop over "
         "the circle's; ABS / no ABS (MB no ABS)"),
        ("power on in a turn (mu 0.2, 4 m/s, full throttle): time to 0.5 rad of yaw without "
         "traction control (MB); with it"),
        ("mu 1 -> 0.2 halfway through a 3 s lane change at 50 km/h: largest deviation from the "
         "dry path (MB), end offset (MB)"),
        "1 m/s to 50 km/h, full throttle (s)",
        "checks passed",
    ]
    columns = [_vehicle_column(src.json(n)) for n in VEHICLE_REPORTS]
    return markdown_table(["figure (against the reference)", "default car", "bmw_320i"],
                          [[t, *cells] for t, *cells in zip(titles, *columns)])


# The scenario files of results/mpc/curved, in its table's order.
CURVED_FILES = ("FRA_Anglet-1_1_T-1", "USA_US101-3_3_T-1", "USA_US101-4_1_T-1",
                "DEU_A9-3_1_T-1", "ZAM_Tutorial-1_1_T-1", "ZAM_Merge-1_1_T-1")
CURVED = tuple(f"results/mpc/curved/{f}_{c}.json" for f in CURVED_FILES for c in ("pid", "mpc"))


def mpc_curved(src: Sources) -> str:
    """The rule on each scenario file tracked by the PID pair and by the MPC (one episode)."""
    rows = []
    for name in CURVED:
        d = src.json(name)
        e = d["per_episode"][0]
        mpc = d["controller"] == "mpc"
        solves = (f"{number(d['mpc_solve_cpu_ms_p50'], 2)} / {number(d['mpc_solve_cpu_ms_p95'], 2)}"
                  f" / {number(d['mpc_solve_cpu_ms_max'], 2)} ({number(d['mpc_solve_ms_p50'], 2)}"
                  f" / {number(d['mpc_solve_ms_p95'], 2)} / {number(d['mpc_solve_ms_max'], 2)}),"
                  f" {d['mpc_fallbacks']}") if mpc else "-"
        rows.append([e["scenario_id"], "MPC" if mpc else "PID",
                     f"{e['termination']} at {number(e['time_s'], 2)} s",
                     number(e["peak_offset_follow_m"], 3), number(e["rms_offset_follow_m"], 3),
                     number(e["peak_path_error_m"], 3), number(e["rms_jerk"], 2), solves])
    return markdown_table(["file", "tracker", "end", "peak offset, following [m]",
                           "RMS offset, following [m]", "peak path error [m]",
                           "RMS jerk [m/s^3]",
                           "solve CPU ms p50 / p95 / max (wall), fallbacks"], rows)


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


# --- benchmarks/README.md -------------------------------------------------------------------

BENCH = "benchmarks/results/bench.json"
TRAIN_BENCH = "benchmarks/results/train_bench_hddqn-pid-lstm_seed0.json"
TUNE_PID = ("benchmarks/results/tune_pid.json", "results/pid/report.json")
DEFAULT_GAINS = "controllers/default_gains.json"
TYRE_ASSIST = "benchmarks/results/tyre_assist_cost.json"
STEP_PROFILE = "benchmarks/results/step_profile.json"
# The benchmarks' targets: (figure, at least / at most, bound).
SPEED_TARGETS = {"realtime_factor": 300.0, "env_over_raw": 0.75, "env_over_highway_env": 4.0}
RENDER_FPS_TARGET = 20.0
TRAIN_TARGETS = {"train_wall_seconds": ("at most", 600.0), "success_rate": ("at least", 98.0),
                 "collision_rate": ("at most", 2.0), "lane_invasion_rate": ("at most", 0.0)}
TUNE_PID_TARGET_S = 120.0


def _meets(value: float | None, bound: float, at_least: bool = True) -> str:
    if value is None or not math.isfinite(value):
        return "not measured"
    return "met" if (value >= bound if at_least else value <= bound) else "not met"


def _made_by(src: Sources, name: str) -> str:
    """A sentence naming what made a benchmark file: the command, the code version, the
    libraries that decide its figures, the machine with its load at the start and end, and the
    wall time (its provenance record)."""
    record = src.json(name).get("provenance")
    if not record:
        return f"`{name}` holds no record of the command, code version or machine that made it."
    libs, machine = record["libraries"], record["machine"]
    load = machine.get("load_average_1min") or {}
    extra = "".join(f", {k} {libs[k]}" for k in ("torch", "highway-env")
                    if libs.get(k, "absent") != "absent")
    where = (f"1-minute load {number(load.get('start'), 1)} at the start and "
             f"{number(load.get('end'), 1)} at the end" if load else "load not recorded")
    return _wrap(f"`{name}`: made by `{record['command']}` at {record['code_version']} "
                 f"(MuJoCo {libs['mujoco']}, numpy {libs['numpy']}{extra}, Python "
                 f"{libs['python']}) on {machine['cpu_count']} cores, {where}, in "
                 f"{record['wall_seconds']:.0f} s.")


def bench_speed(src: Sources) -> str:
    """benchmarks/README.md: `hrl-mujoco bench`'s real-time figures, each target judged."""
    b = src.json(BENCH)
    on, off = (b[f"tyres_assists_{k}_realtime_factor"] for k in ("on", "off"))
    rows = [
        ["env with the slot policy (`realtime_factor`)", f"{b['realtime_factor']:.0f}x",
         f"at least {SPEED_TARGETS['realtime_factor']:g}x",
         _meets(b["realtime_factor"], SPEED_TARGETS["realtime_factor"])],
        ["the same model stepped bare (`raw_mj_step_realtime_factor`)",
         f"{b['raw_mj_step_realtime_factor']:.0f}x", "", ""],
        ["env over bare `mj_step` (`env_over_raw`)", f"{b['env_over_raw']:.2f}",
         f"at least {SPEED_TARGETS['env_over_raw']:g}",
         _meets(b["env_over_raw"], SPEED_TARGETS["env_over_raw"])],
        [" ".join(filter(None, ("highway-env", b.get("highway_env_version"),
                                "(`highway_env_realtime_factor`)"))),
         f"{number(b['highway_env_realtime_factor'], 0)}x", "", ""],
        ["env over highway-env (`env_over_highway_env`)",
         f"{number(b['env_over_highway_env'], 2)}x",
         f"at least {SPEED_TARGETS['env_over_highway_env']:g}x",
         _meets(b["env_over_highway_env"], SPEED_TARGETS["env_over_highway_env"])],
        ["CommonRoad single-track / kinematic env over the MuJoCo env",
         f"{b['single_track_over_mujoco']:.2f}x / {b['kinematic_over_mujoco']:.2f}x", "", ""],
        ["env with the MPC tracker (`mpc_realtime_factor`), over the PID env",
         f"{number(b['mpc_realtime_factor'], 0)}x, {number(b['mpc_over_pid'], 2)}", "", ""],
        ["MPC solve time, thread CPU p50 / p99 / largest",
         (f"{number(b['mpc_solve_cpu_ms_p50'], 2)} / {number(b['mpc_solve_cpu_ms_p99'], 2)} / "
          f"{number(b['mpc_solve_cpu_ms_max'], 2)} ms ({b['mpc_solves']} solves, "
          f"{b['mpc_fallbacks']} fallbacks)"), "", ""],
        [("peak tyre with ABS, traction and stability control over the Coulomb tyre without "
          "them (`tyres_assists_on_over_off`)"),
         (f"{b['tyres_assists_on_over_off']:.2f} ({on:.0f}x against {off:.0f}x; "
          f"{b['tyres_assists_cost_us_per_control_period']:+.0f} us a control period)"),
         "", ""],
    ]
    return (markdown_table(["figure", "value", "target", "target met"], rows) + "\n\n"
            + _wrap(f"{b['episodes']} episodes in {b['rounds']} rounds, "
                    f"{b['simulated_seconds']:.0f} simulated seconds of the env. ")
            + "\n" + _made_by(src, BENCH))


def bench_render(src: Sources) -> str:
    """benchmarks/README.md: `hrl-mujoco bench --render`'s frame rates against the target."""
    b = src.json(BENCH)
    rows = [[f"renderer alone (`render_fps`), {b['render_size']}", f"{b['render_fps']:.0f} fps",
             f"at least {RENDER_FPS_TARGET:g} fps", _meets(b["render_fps"], RENDER_FPS_TARGET)],
            ["a frame every control period of a running episode (`render_fps_with_physics`)",
             f"{b['render_fps_with_physics']:.0f} fps", f"at least {RENDER_FPS_TARGET:g} fps",
             _meets(b["render_fps_with_physics"], RENDER_FPS_TARGET)]]
    return (markdown_table(["figure", "value", "target", "target met"], rows) + "\n\n"
            + _made_by(src, BENCH))


def train_bench(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/train_bench.py's run, each target judged."""
    r = src.json(TRAIN_BENCH)
    e = r["eval"]

    def judged(key: str, value: float, unit: str) -> list[str]:
        how, bound = TRAIN_TARGETS[key]
        return [f"{how} {bound:g}{unit}", _meets(value, bound, how == "at least")]

    rows = [[f"training wall time, {r['episodes']} episodes", f"{r['train_wall_seconds']:.0f} s",
             *judged("train_wall_seconds", r["train_wall_seconds"], " s")],
            ["of it network updates", f"{r['update_wall_seconds']:.0f} s ({r['updates']} updates)",
             "", ""],
            [(f"evaluation success, {e['episodes']} episodes (seeds {e['seed']}-"
              f"{e['seed'] + e['episodes'] - 1})"), f"{e['success_rate']:.1f}%",
             *judged("success_rate", e["success_rate"], "%")],
            ["evaluation collision", f"{e['collision_rate']:.1f}%",
             *judged("collision_rate", e["collision_rate"], "%")],
            ["evaluation lane invasion", f"{e['lane_invasion_rate']:.1f}%",
             *judged("lane_invasion_rate", e["lane_invasion_rate"], "%")],
            ["first episode where the running success (100 learning episodes) reached 90%",
             str(r["first_episode_running_success_90"]), "", ""],
            ["running success of the last 100 learning episodes (exploration on)",
             f"{r['final_running_success_rate']:.0f}%", "", ""],
            ["evaluation wall time", f"{r['eval_wall_seconds']:.0f} s", "", ""],
            ["peak RSS", f"{r['peak_rss_mib']:.0f} MiB", "", ""]]
    noise = "no observation noise" if not r["noise_std"] else f"noise {r['noise_std']:g}"
    return (markdown_table(["figure", "value", "target", "target met"], rows) + "\n\n"
            + _wrap(f"{r['method']}, training seed {r['seed']}, {noise}.") + "\n"
            + _made_by(src, TRAIN_BENCH))


def tune_pid_time(src: Sources) -> str:
    """benchmarks/README.md: tune-pid's wall time per phase in its reports, against the target,
    and whether the run gave the committed default gains."""
    gains = src.json(DEFAULT_GAINS)
    rows = []
    for name in TUNE_PID:
        r = src.json(name)
        w = r["wall_seconds"]
        same = all(r["gains"][k] == gains[k] for k in ("longitudinal", "lateral"))
        rows.append([f"`{name}`", f"{w['identification']:.1f} s", f"{w['design']:.1f} s",
                     f"{w['total']:.1f} s",
                     _meets(w["total"], TUNE_PID_TARGET_S, at_least=False),
                     "yes" if same else "no"])
    return (markdown_table(["report", "identification", "design", "total",
                            f"total under {TUNE_PID_TARGET_S:g} s",
                            f"gains equal `{DEFAULT_GAINS}`"], rows)
            + "\n\n" + "\n".join(_made_by(src, n) for n in TUNE_PID))


TYRE_VARIANT_NAMES = {
    "as_is": "Coulomb tyre, no traction or stability control",
    "peak": "peak tyre",
    "peak_tc_sc": "peak tyre, traction and stability control",
    "as_is_patch": "Coulomb, no assists, ice patch (x 20-40 m, mu 0.2)",
    "peak_tc_sc_patch": "peak tyre and assists, ice patch",
}


def tyre_assist_cost(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/tyre_assist_cost.py's cost per control period."""
    r = src.json(TYRE_ASSIST)
    m = r["medians"]
    rows = [[TYRE_VARIANT_NAMES.get(k, k), f"{v['us_per_control_period']:.0f}",
             f"{v['cpu_us_per_control_period']:.0f}", f"{v['realtime_factor']:.0f}x",
             f"{v['realtime_factor_over_as_is']:.3f}"] for k, v in m.items()]
    return (markdown_table(["car", "us per control period, wall",
                            "us per control period, thread CPU", "real-time factor",
                            "real-time factor over the first row's, same round"], rows)
            + "\n\n" + _wrap(f"{r['episodes_per_round']} episodes a variant in each of "
                              f"{r['rounds']} rounds; medians over the rounds.")
            + "\n" + _made_by(src, TYRE_ASSIST))


STAGE_ROWS = (("mj_step", 0), ("forward", 1), ("position", 2), ("kinematics", 3),
              ("inertia", 3), ("collision", 3), ("broad phase", 4), ("narrow phase", 4),
              ("make constraints", 3), ("velocity", 2), ("actuation", 2),
              ("constraint solver", 2), ("advance (integrator)", 1))
PART_ROWS = (("env.step", "env.step, all"), ("mj_step", "mj_step (10 steps)"),
             ("chassis update", "chassis update (tyres, brakes, assists; sim/chassis.py)"),
             ("tyre/assist per step", "tyre and assist updates before single steps"),
             ("state read (ego)", "state read (`physics.ego`)"),
             ("traffic", "traffic (`task.before_control_period`)"),
             ("controller", "controller (PID tracking)"),
             ("events", "events (`task.control_period_events`)"),
             ("observation", "observation (once a decision)"),
             ("rest of env.step", "the rest of env.step"), ("policy", "slot policy"))


def step_profile(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/step_profile.py's stage and control-period tables."""
    r = src.json(STEP_PROFILE)
    vehicles = r["vehicles"]
    names = [Path(v).stem for v in vehicles]
    stages = [["&nbsp;" * 2 * indent + label,
               *(f"{v['stage_us_per_physics_step'][label]:.1f}" for v in vehicles.values())]
              for label, indent in STAGE_ROWS]

    def part(v: dict[str, Any], key: str) -> str:
        us = v["part_us_per_control_period"]
        share = f" ({100 * us[key] / us['env.step']:.0f}%)" if key != "env.step" else ""
        return f"{us[key]:.1f}{share}"

    parts = [[label, *(part(v, key) for v in vehicles.values())] for key, label in PART_ROWS]
    parts.append(["updates before single steps, per control period",
                  *(f"{v['per_step_updates'] / max(v['control_periods'], 1):.2f}"
                    for v in vehicles.values())])
    solver = "; ".join(
        f"{n}: {s['nbody']:.0f} bodies, {s['nv']:.0f} dof, {s['ngeom']:.0f} geoms, "
        f"{s['ncon']:.1f} contacts and {s['nefc']:.1f} constraint rows a sampled step, "
        f"{s['iterations']:.2f} solver iterations on average ({s['max_iterations']:.0f} at most)"
        for n, s in zip(names, (v["solver"] for v in vehicles.values())))
    return (markdown_table(["stage (us per physics step)", *names], stages) + "\n\n"
            + markdown_table(["part (us per control period, share of env.step)", *names], parts)
            + "\n\n" + _wrap(f"{r['episodes']} slot-pid episodes per vehicle; MuJoCo's timers "
                              f"with the {r['timer_clock']} clock. {solver}.")
            + "\n" + _made_by(src, STEP_PROFILE))


COMMONROAD_SPEED = "benchmarks/commonroad_speed.json"


def commonroad_speed(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/commonroad_speed.py's two trees per scenario file,
    medians over the rounds (ranges in brackets)."""
    runs = src.json(COMMONROAD_SPEED)["runs"]

    def ranged(values: list[float], decimals: int, suffix: str = "") -> str:
        return (f"{statistics.median(values):.{decimals}f}{suffix} ({min(values):.{decimals}f}-"
                f"{max(values):.{decimals}f})")

    rows = []
    for name in dict.fromkeys(r["file"] for r in runs):
        for version in ("old", "new"):
            mine = [r for r in runs if r["file"] == name and r["version"] == version]
            rows.append([
                f"{Path(name).stem} ({mine[0]['obstacles']}), {version}",
                f"{statistics.median(r['realtime_factor'] for r in mine):.1f}x",
                ranged([r["cpu_realtime_factor"] for r in mine], 1, "x"),
                ranged([r["raw_mj_step_cpu_realtime_factor"] for r in mine], 1, "x"),
                ranged([r["read_seconds"] + r["scene_seconds"] for r in mine], 2),
                (f"{statistics.median(r['read_seconds'] for r in mine):.2f}, "
                 f"{statistics.median(r['scene_seconds'] for r in mine):.2f}")])
    record = src.json(COMMONROAD_SPEED)
    made = (_made_by(src, COMMONROAD_SPEED) if record.get("provenance") else _wrap(
        f"`{COMMONROAD_SPEED}`: made by `{record['command']}`; the file records no code "
        "version, machine or load."))
    return (markdown_table(["file (recorded vehicles), version", "env, wall", "env, CPU",
                            "bare mj_step, CPU", "read + scene [s]", "read, scene [s]"], rows)
            + "\n\n" + made)


COMMONROAD_BENCH = tuple(f"results/commonroad/bench/{m}.json" for m in MODELS)
COMMONROAD_TARGET = 100.0  # x real time with the rule, the file with the most recorded vehicles


def commonroad_models(src: Sources) -> str:
    """docs/commonroad.md: `bench --scenario` on the scenario set for each vehicle model: per
    file the read and scene-build times (MuJoCo's run) and, per model, the env with the rule
    against the bare model."""
    runs = {m: {f["scenario_id"]: f for f in src.json(name)["scenarios"]}
            for m, name in zip(MODELS, COMMONROAD_BENCH)}
    rows = []
    for sid, f in runs["mujoco"].items():
        rows.append([sid, str(f["obstacles"]), f"{f['read_seconds']:.2f}",
                     f"{f['build_seconds']:.2f}"]
                    + [f"{runs[m][sid]['realtime_factor']:.1f} / "
                       f"{runs[m][sid]['raw_step_realtime_factor']:.0f}" for m in MODELS])
    busiest = max(runs["mujoco"].values(), key=lambda f: f["obstacles"])
    target = (f"Target: at least {COMMONROAD_TARGET:g}x real time on MuJoCo with the rule on the "
              f"file with the most recorded vehicles ({busiest['scenario_id']}, "
              f"{busiest['obstacles']}): {busiest['realtime_factor']:.1f}x, "
              f"{_meets(busiest['realtime_factor'], COMMONROAD_TARGET)}; reading plus building "
              f"under 2 s on every file: "
              + _meets(max(f["read_seconds"] + f["build_seconds"]
                           for f in runs["mujoco"].values()), 2.0, at_least=False) + ".")
    return (markdown_table(["file", "recorded vehicles", "read [s]", "MuJoCo scene [s]",
                            "MuJoCo: env / bare", "ST: env / bare", "KS: env / bare"], rows)
            + "\n\n" + _wrap(target) + "\n\n"
            + "\n".join(_made_by(src, name) for name in COMMONROAD_BENCH))


CROSSCHECK = "results/commonroad/crosscheck/check.json"


def _crosscheck_made_by(src: Sources) -> str:
    record = src.json(CROSSCHECK)["provenance"]
    libs = record["libraries"]
    return _wrap(f"`{CROSSCHECK}`: made by benchmarks/commonroad_crosscheck.py in a venv with "
                 f"commonroad-io {libs['commonroad-io']}, commonroad-drivability-checker "
                 f"{libs['commonroad-drivability-checker']} and commonroad-crime "
                 f"{libs['commonroad-crime']} (Python {libs['python']}), on the solution "
                 f"files of {len(record['evaluate'])} `evaluate` runs beside it (their "
                 f"commands in its provenance record), in {record['wall_seconds']:.0f} s.")


def commonroad_feasibility(src: Sources) -> str:
    """docs/commonroad.md: the drivability checker's KS and ST feasibility of each file's
    driven trajectory, and where the first infeasible transition is."""
    episodes = src.json(CROSSCHECK)["per_episode"]
    rows = []
    for e in episodes:
        f = e["feasible"]
        first = []
        for model in ("KS", "ST"):
            where = f.get(f"{model}_first_infeasible")
            if where:
                first.append(f"{model}: step {where['time_step']}, steering rate "
                             f"{where['steering_angle_speed']:.2g} rad/s, "
                             f"{100 * where['position_error_m']:.1f} cm off")
        rate = (f"{abs(e['max_steering_rate_rad_s']):.2f} ({e['max_steering_rate_step']})"
                if e["max_steering_rate_rad_s"] is not None else "-")
        rows.append([e["scenario_id"], str(e["states"]), rate]
                    + ["yes" if f[m] else "no" for m in ("KS", "ST")] + ["; ".join(first)])
    shares = ", ".join(f"{m} {sum(e['feasible'][m] for e in episodes)} of {len(episodes)}"
                       for m in ("KS", "ST"))
    return (markdown_table(["file", "states", "largest steering rate [rad/s] (step)",
                            "KS feasible", "ST feasible", "first infeasible transition"], rows)
            + f"\n\nFeasible over the {len(episodes)} files: {shares}.\n\n"
            + _crosscheck_made_by(src))


def commonroad_crime(src: Sources) -> str:
    """docs/commonroad.md: evaluate's TTC and THW against the same definitions on crime's
    reference path and against commonroad-crime's own measures."""
    def s(value: float | None, decimals: int) -> str:
        return "-" if value is None else f"{value:.{decimals}f}"

    rows = [[e["scenario_id"], s(e["min_ttc_s"], 3), s(e["crime_path_min_ttc_s"], 3),
             s(e["crime_min_ttc_s"], 2), s(e["min_thw_s"], 3), s(e["crime_path_min_thw_s"], 3),
             s(e["crime_min_thw_s"], 2), s(e["crime_min_hw_m"], 2)]
            for e in src.json(CROSSCHECK)["per_episode"]]
    return markdown_table(["file", "TTC ours", "TTC path", "TTC crime", "THW ours", "THW path",
                           "THW crime", "HW crime [m]"], rows)


LIBRARY_RUNS = "results/reproducibility/libraries"
LIBRARY_VARIANTS = ("numpy_2.3.5_scipy_1.15.3", "mujoco_3.17.0", "python_3.12")
LIBRARY_FILES = tuple(f"{LIBRARY_RUNS}/{n}.json" for n in ("pinned", *LIBRARY_VARIANTS))


def _differences(ours: list[float], pinned: list[float]) -> str:
    """How many of the values differ from the pinned run's, and by how much at most."""
    rel = [abs(a - b) / abs(b) if b else abs(a - b) for a, b in zip(ours, pinned) if a != b]
    if not rel:
        return f"0 of {len(pinned)}"
    return f"{len(rel)} of {len(pinned)}, up to {max(rel):.1e}"


def reproducibility_libraries(src: Sources) -> str:
    """docs/reproducibility.md: the slot rule's returns and figures with other library versions
    against constraints.txt's on Python 3.11 (results/reproducibility/slot_rule_figures.py)."""
    pinned = src.json(LIBRARY_FILES[0])
    base_libs = pinned["provenance"]["libraries"]
    rows = []
    for name in LIBRARY_FILES[1:]:
        run = src.json(name)
        libs = run["provenance"]["libraries"]
        changed = ", ".join(f"{k} {libs[k]}" for k in libs if libs[k] != base_libs.get(k))
        row = [changed]
        for method in ("slot-pid", "slot-mpc"):
            keys = list(pinned[method]["figures"])
            row += [_differences(run[method]["returns"], pinned[method]["returns"]),
                    _differences([run[method]["figures"][k] for k in keys],
                                 [pinned[method]["figures"][k] for k in keys])]
        rows.append(row)
    lib = ", ".join(f"{k} {base_libs[k]}" for k in ("mujoco", "numpy", "scipy", "python"))
    return (markdown_table(["apart from the pinned versions", "slot-pid returns",
                            "slot-pid figures", "slot-mpc returns", "slot-mpc figures"], rows)
            + "\n\n" + _wrap(f"Differing values of each run against `{LIBRARY_FILES[0]}` "
                               f"({lib}), relative; every file's provenance names the machine "
                               f"({pinned['provenance']['machine']['simd']}) and its command."))


DESIGN_FACTS = "benchmarks/results/design_facts.json"


def design_wheels(src: Sources) -> str:
    """docs/DESIGN.md: the ego's turn on ellipsoid and cylinder tyres against the kinematic
    bicycle (benchmarks/design_facts.py)."""
    rows = [[r["shape"], f"{r['dt_s']:g}", f"{r['front_wheel_angle_rad']:.4f}",
             f"{r['yaw_rate_rad_s']:.4f}", f"{r['yaw_rate_over_kinematic']:.3f}",
             f"{r['yaw_rate_over_kinematic_at_command']:.3f}",
             f"{r['tyre_contacts_min']}" if r["tyre_contacts_min"] == r["tyre_contacts_max"]
             else f"{r['tyre_contacts_min']}-{r['tyre_contacts_max']}",
             f"{r['straight_lateral_drift_m']:.0e}"]
            for r in src.json(DESIGN_FACTS)["wheel_shape"]]
    return markdown_table(["tyre", "dt [s]", "wheel angle [rad]", "yaw rate [rad/s]",
                           "over the bicycle at that angle", "over the bicycle at the command",
                           "tyre contacts", "straight drift [m]"], rows)


def design_costs(src: Sources) -> str:
    """docs/DESIGN.md: one MuJoCo step, dm_control's step(), CommonRoad's model calls, RK4's
    substep and the IDM cut-in (benchmarks/design_facts.py)."""
    d = src.json(DESIGN_FACTS)
    rows = [[name.replace("_", " "), f"{r['mj_step_us']:.1f}", f"{r['mj_step_nstep_us']:.1f}",
             f"{r['realtime_factor']:.0f}x", f"{r['dm_control_step_us']:.1f}",
             f"{r['dm_control_overhead_us']:.1f}"] for name, r in d["step_costs"].items()]
    ref, rk4 = d["reference_models"], d["rk4_substep"]
    cuts = {c["traffic_model"]: c for c in d["cut_in"]}

    def cut(model: str) -> str:
        return ", ".join(f"{r['collisions']} at {r['gap_m']:g} m" for r in cuts[model]["gaps"])

    episodes = cuts["idm"]["gaps"][0]["episodes"]
    text = (f"CommonRoad's `vehicle_dynamics_st` costs {ref['vehicle_dynamics_st_us']:.1f} us a "
            f"call, `vehicle_dynamics_ks_cog` {ref['vehicle_dynamics_ks_cog_us']:.1f} us. RK4 "
            f"on ST at one step per {rk4['max_substep_s']:g} s control period against "
            f"{1000 * rk4['fine_step_s']:g} ms steps, slot-rule seeds "
            f"{', '.join(map(str, rk4['seeds']))}: the lateral position within "
            f"{1000 * rk4['max_lateral_difference_m']:.2f} mm; ST's fastest mode has "
            f"k = {rk4['st_fastest_mode_k_per_s']:.0f} /s (lambda about k / v). The cut-in rule "
            f"on `dense`, collisions in {episodes} episodes by the smallest centre-to-centre "
            f"gap it cuts into: with the IDM drivers {cut('idm')}; with the paper's scripted "
            f"followers (speed servo lag {cuts['script']['servo_time_s']:.2f} s) "
            f"{cut('script')}.")
    return (markdown_table(["model", "mj_step [us]", "mj_step(nstep) [us]", "real time",
                            "dm_control step() [us]", "dm_control's extra [us]"], rows)
            + "\n\n" + _wrap(text) + "\n\n" + _made_by(src, DESIGN_FACTS))


STEP_VARIANTS = "benchmarks/results/step_variants.json"
STEP_VARIANT_NAMES = {
    "as_is": "as is",
    "pairs_only": "pairs only (no geom collides but the tyre pairs)",
    "traffic_apart": "traffic collides with the ego only",
    "tolerance_1e-6": "tolerance 1e-6",
    "tolerance_1e-4": "tolerance 1e-4",
    "iterations_1": "1 Newton iteration, 10 line search",
    "cg": "CG solver",
    "pgs": "PGS solver",
    "euler": "Euler",
    "implicit": "implicit",
    "rk4": "RK4",
    "no_warmstart": "no warm start",
    "dt_10ms": "dt 10 ms (5 steps a period)",
}


def _change(value: float, where: str) -> str:
    return "0" if value == 0 else f"{value:.1e}" + (f" (`{where}`)" if where else "")


def step_variants(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/step_variants.py's speed and result change of each
    variant of the scene's numerics against the model as it is."""
    r = src.json(STEP_VARIANTS)
    v = r["variants"]
    base_failing = set(v["as_is"].get("checks_failing", []))
    results = r["episodes"] is not None
    rows = []
    for name, f in v.items():
        row = [STEP_VARIANT_NAMES.get(name, name), f"{f['env_speed']:.3f}",
               f"{f['raw_mj_step_speed']:.3f} ({span(f['raw_mj_step_speed_rounds'], 2)})"]
        if results:
            newly = [k for k in f["checks_failing"] if k not in base_failing]
            row += [f"{f['success_rate']:.0f}%",
                    _change(f["metrics_largest_change"], f["metrics_largest_change_at"]),
                    _change(f["check_largest_change"], f["check_largest_change_at"]),
                    f"{f['checks_passed']}/{f['checks']}"
                    + (f" (fails: {', '.join(f'`{k}`' for k in newly)})" if newly else "")]
        rows.append(row)
    head = ["variant", "env speed", "bare mj_step speed (per-round range)"]
    if results:
        head += ["slot-pid success", "largest change, slot-pid metrics",
                 "largest change, vehicle-check figures", "quick checks pass"]
    runs = (f"Speed: {r['rounds']} interleaved rounds of {r['speed_episodes']} slot-pid "
            f"episodes a variant, {r['speed_clock']}, medians of the per-round ratios to as is.")
    if results:
        failing = sorted(base_failing)
        runs += (f" Results: {r['episodes']} slot-pid episodes and `vehicle-check --quick` "
                 f"per variant; quick checks failing as the model is: "
                 + (", ".join(f"`{k}`" for k in failing) if failing else "none") + ".")
        steer = [(label, s) for n, label in (("as_is", "as is"), ("dt_10ms", "dt 10 ms"))
                 if n in v for s in v[n]["step_steer"]]
        if steer:
            runs += " Step steer yaw-rate rise time t90 against the single-track model's: " + (
                "; ".join(f"{label}, {s['speed_m_s']:g} m/s: {s['t90_s']:.3f} s against "
                          f"{s['single_track_t90_s']:.3f} s ({s['t90_ratio']:.2f}, within "
                          f"25%: {'yes' if s['checks']['t90_within_25pct'] else 'no'})"
                          for label, s in steer)) + "."
    return (markdown_table(head, rows) + "\n\n" + _wrap(runs) + "\n"
            + _made_by(src, STEP_VARIANTS))


VECTOR_ENV = "benchmarks/results/vector_env.json"
VECTOR_MODES = {"single": "one env", "process": "vector, processes", "thread": "vector, threads",
                "sync": "vector, in turn"}


def vector_env(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/vector_env.py's throughput of the vector env's modes
    against one env, with the load after every round."""
    r = src.json(VECTOR_ENV)
    rows = [[VECTOR_MODES.get(mode, mode),
             f"{f['realtime_factor']:.0f}x ({span(f['realtime_factor_rounds'], 0, suffix='x')})",
             "1" if mode == "single" else
             f"{f['over_single']:.2f} ({span(f['over_single_rounds'], 2)})",
             "1" if mode == "single" else f"{f['cpu_per_simulated_over_single']:.3f}"]
            for mode, f in r["runs"].items()]
    b = r["rollout_batches"]
    loads = ", ".join(number(x, 1) for x in r["load_average_1min_rounds"])
    text = (f"{r['num_envs']} scenes, {r['rounds']} interleaved rounds of "
            f"{r['episodes_per_round']} slot-policy episodes a run; 1-minute load at the start "
            f"and after each round: {loads}. Physics batches of one control period, "
            f"{r['num_envs']} scenes: `mj_step` in turn {b['serial_us']:.0f} us, one "
            f"`mujoco.rollout` call ({r['num_envs']} threads) {b['rollout_us']:.0f} us "
            f"({b['rollout_us'] / b['serial_us']:.2f} times as long).")
    return (markdown_table(["run", "real-time factor (median; range)",
                            "throughput over one env (median of rounds; range)",
                            "CPU seconds per simulated second, over one env's"], rows)
            + "\n\n" + _wrap(text) + "\n" + _made_by(src, VECTOR_ENV))


STARTUP_EVAL = "benchmarks/results/startup_eval.json"


def startup_eval(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/startup_eval.py's start-up and evaluate --num-envs wall
    times."""
    r = src.json(STARTUP_EVAL)
    w, e = r["wall_seconds"], r["episodes"]

    def times(key: str) -> str:
        return f"{statistics.median(w[key]):.1f} s ({span(w[key], 1, suffix=' s')})"

    rows = [["`hrl-mujoco --version`", times("version")],
            [f"`hrl-mujoco evaluate --episodes {e} --num-envs 1`", times("evaluate_1")],
            [f"`hrl-mujoco evaluate --episodes {e} --num-envs 2`", times("evaluate_2")],
            ["`--num-envs 2` over `--num-envs 1`, same round (speed-up)",
             span(r["num_envs_2_over_1"], 2, suffix="x")]]
    loads = span(r["load_average_1min_runs"], 1)
    text = (f"Wall time of each command as a fresh process, median over {r['rounds']} rounds "
            f"(range), the evaluations alternating; 1-minute load {loads} before the commands. "
            f"The metrics of every evaluation are "
            + ("equal" if r["metrics_equal"] else "not all equal")
            + " (their JSON less wall time and provenance).")
    return (markdown_table(["command", "wall time"], rows) + "\n\n" + _wrap(text) + "\n"
            + _made_by(src, STARTUP_EVAL))


SWEEP_METHODS = "results/sweep/methods/sweep.csv"
SWEEP_RANDOMIZED = "results/sweep/randomized/sweep.csv"


def _by_policy(rows: list[dict[str, str]]) -> dict[str, list[dict[str, str]]]:
    out: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        out.setdefault(row["policy"], []).append(row)
    return out


def _point(row: dict[str, str]) -> str:
    return f"mu {float(row['tyre_friction']):g}, delay {1000 * float(row['actuator_delay']):g} ms"


def sweep_methods(src: Sources) -> str:
    """docs/scenarios.md: each policy of results/sweep/methods over its friction and delay
    points: its success range (and the point of its lowest), its largest collision and lane
    invasion rates and its lateral jerk range."""
    rows = []
    for policy, points in _by_policy(src.csv(SWEEP_METHODS)).items():
        success = [float(r["success_rate"]) for r in points]
        lowest = min(points, key=lambda r: float(r["success_rate"]))
        jerk = [float(r["jerk_lat_rms"]) for r in points]
        rows.append([policy, span(success, 0),
                     _point(lowest) if min(success) < max(success) else "-",
                     number(max(float(r["collision_rate"]) for r in points), 0),
                     number(max(float(r["lane_invasion_rate"]) for r in points), 0),
                     span(jerk, 2)])
    return markdown_table(["Policy", "Success % over the points", "lowest at",
                           "Collision %, highest", "Lane invasion %, highest",
                           "Lat. jerk RMS m/s³"], rows)


def sweep_randomized(src: Sources) -> str:
    """docs/scenarios.md: success of the agent trained on friction 1.0 against the one trained
    on friction drawn per episode, at each friction of results/sweep/randomized."""
    by_policy = _by_policy(src.csv(SWEEP_RANDOMIZED))
    frictions = sorted({float(r["tyre_friction"]) for r in src.csv(SWEEP_RANDOMIZED)},
                       reverse=True)
    rows = [[policy] + [number(next(float(r["success_rate"]) for r in points
                                    if float(r["tyre_friction"]) == mu), 0)
                        for mu in frictions]
            for policy, points in by_policy.items()]
    return markdown_table(["Policy"] + [f"success % at mu {mu:g}" for mu in frictions], rows)


BLOCKS: dict[str, BlockSpec] = {
    "ablations": BlockSpec(tuple(ABLATIONS), ablations),
    "mpc-curved": BlockSpec(CURVED, mpc_curved),
    "mpc-headline": BlockSpec(MPC + BENCH_RUNS, mpc_headline),
    "mpc-comparison": BlockSpec(MPC_RUNS, mpc_comparison),
    "mpc-bench-runs": BlockSpec(BENCH_RUNS, mpc_bench_runs),
    "mpc-noise": BlockSpec(MPC_NOISE, mpc_noise),
    "mpc-targets": BlockSpec(MPC_RUNS, mpc_targets),
    "mpc-solve-times": BlockSpec((SOLVE_TIMES,), mpc_solve_times),
    "cell-wall-times": BlockSpec((TABLE,), cell_wall_times),
    "pipeline-closing": BlockSpec((PIPELINE,), pipeline_closing),
    "evaluate-example": BlockSpec((PIPELINE_RULE,), evaluate_example),
    "vehicle-checks": BlockSpec(VEHICLE_REPORTS, vehicle_checks),
    "pid-tuning": BlockSpec(PID_REPORTS, pid_tuning),
    "pid-slot-rule": BlockSpec(PID_EVALS, pid_slot_rule),
    "table-i-headline": BlockSpec((TABLE,), table_i_headline),
    "table-i-intervals": BlockSpec((TABLE,), table_i_intervals),
    "table-i-tracking": BlockSpec((TABLE,), table_i_tracking),
    "table-i-decisions": BlockSpec((TABLE,), table_i_decisions),
    "table-i-claims": BlockSpec((TABLE,), table_i_claims),
    "table-i-verdicts": BlockSpec((TABLE,), table_i_verdicts),
    "scenarios-headline": BlockSpec((SCENARIOS, NO_ASSISTS), scenarios_headline),
    "scenarios-rule": BlockSpec((SCENARIOS, NO_ASSISTS), scenarios_rule),
    "transfer-trained": BlockSpec(TRANSFER, transfer_trained),
    "transfer-comparisons": BlockSpec(TRANSFER, transfer_comparisons),
    "mpc-tracking": BlockSpec(MPC, mpc_tracking),
    "realtime-factors": BlockSpec(BENCH_PAIR + BENCH_RUNS, realtime_factors),
    "bench-speed": BlockSpec((BENCH,), bench_speed),
    "bench-render": BlockSpec((BENCH,), bench_render),
    "train-bench": BlockSpec((TRAIN_BENCH,), train_bench),
    "tune-pid-time": BlockSpec((*TUNE_PID, DEFAULT_GAINS), tune_pid_time),
    "tyre-assist-cost": BlockSpec((TYRE_ASSIST,), tyre_assist_cost),
    "step-profile": BlockSpec((STEP_PROFILE,), step_profile),
    "commonroad-speed": BlockSpec((COMMONROAD_SPEED,), commonroad_speed),
    "commonroad-models": BlockSpec(COMMONROAD_BENCH, commonroad_models),
    "step-variants": BlockSpec((STEP_VARIANTS,), step_variants),
    "commonroad-feasibility": BlockSpec((CROSSCHECK,), commonroad_feasibility),
    "commonroad-crime": BlockSpec((CROSSCHECK,), commonroad_crime),
    "design-wheels": BlockSpec((DESIGN_FACTS,), design_wheels),
    "reproducibility-libraries": BlockSpec(LIBRARY_FILES, reproducibility_libraries),
    "design-costs": BlockSpec((DESIGN_FACTS,), design_costs),
    "vector-env": BlockSpec((VECTOR_ENV,), vector_env),
    "startup-eval": BlockSpec((STARTUP_EVAL,), startup_eval),
    "sweep-methods": BlockSpec((SWEEP_METHODS,), sweep_methods),
    "sweep-randomized": BlockSpec((SWEEP_RANDOMIZED,), sweep_randomized),
}


# --- the command -------------------------------------------------------------------------------

def documents(root: Path) -> list[Path]:
    """The markdown files under ``root`` that may hold blocks, sorted, each once."""
    found = {p for pattern in DOCUMENTS for p in root.glob(pattern) if p.is_file()}
    return sorted(found)


def _generated(block: Block, src: Sources, where: str) -> tuple[tuple[str, ...], str]:
    spec = BLOCKS.get(block.name)
    if spec is None:
        raise UserError(f"{where}:{block.begin + 1}: unknown report block '{block.name}' "
                        f"(known: {', '.join(BLOCKS)})")
    return spec.sources, spec.make(src)


def _blocks(root: Path) -> Iterator[tuple[Path, str, list[Block]]]:
    for path in documents(root):
        text = path.read_text()
        where = str(path.relative_to(root))
        try:
            blocks = find_blocks(text, where)
        except BlockError as exc:
            raise UserError(str(exc)) from None
        if blocks:
            yield path, text, blocks


def differences(root: str | Path = ".") -> list[str]:
    """'file: block NAME (sources): line N: committed ... | generated ...' for every block whose
    committed text differs from what ``write`` would give (empty: all equal)."""
    root, found = Path(root), []
    src = Sources(root)
    for path, text, blocks in _blocks(root):
        where = str(path.relative_to(root))
        for block in blocks:
            sources, body = _generated(block, src, where)
            committed = "\n".join((begin_marker(block.name, block.sources), *block.body))
            generated = begin_marker(block.name, sources) + "\n" + body.rstrip("\n")
            diff = first_difference(committed, generated)
            if diff is not None:
                line, was, now = diff
                found.append(f"{where}: block {block.name} (from {', '.join(sources)}): line "
                             f"{block.begin + line} differs: committed '{was}', generated "
                             f"'{now}'")
    return found


def write(root: str | Path = ".") -> list[str]:
    """Rewrite every block from its sources; returns the files changed (relative paths)."""
    root, changed = Path(root), []
    src = Sources(root)
    for path, text, _ in list(_blocks(root)):  # every block made before any file is written
        where = str(path.relative_to(root))
        new = replace_blocks(text, lambda b, where=where: _generated(b, src, where))
        if new != text:
            changed.append((path, where, new))
    for path, _, new in changed:
        write_text(path, new)
    return [where for _, where, _ in changed]


def block_count(root: str | Path = ".") -> int:
    return sum(len(blocks) for _, _, blocks in _blocks(Path(root)))
