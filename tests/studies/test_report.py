"""hrl-mujoco report: the published tables equal what the committed result files give."""

import json
import shutil
from pathlib import Path

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.eval.doc_blocks import BlockError, find_blocks, markdown_table
from hrl_mujoco.studies.report import (
    BENCH,
    BLOCKS,
    STEP_VARIANTS,
    TABLE,
    block_count,
    documents,
)

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_text_equals_what_report_writes(capsys):
    assert main(["report", "--check", "--root", str(ROOT)]) == 0
    out = capsys.readouterr().out
    assert out == f"report: all {block_count(ROOT)} blocks equal their sources\n"
    used = {b.name for p in documents(ROOT) for b in find_blocks(p.read_text())}
    assert used == set(BLOCKS)  # every block of the registry is published somewhere


@pytest.fixture
def copy(tmp_path):
    """README.md and the result files its blocks read, in a folder of their own."""
    for block in find_blocks((ROOT / "README.md").read_text()):
        for name in block.sources:
            (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(ROOT / name, tmp_path / name)
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    return tmp_path


def test_a_changed_figure_in_the_text_is_named_and_nothing_is_written(copy, capsys):
    readme = copy / "README.md"
    text = readme.read_text()
    lines = text.split("\n")
    at = next(i for i, ln in enumerate(lines) if ln.startswith("| Slot-based + PID | yes | "))
    success = lines[at].split(" | ")[2].split(" ")[0]  # "91.1" of "91.1 (81)"
    edited = lines[at].replace(f"| yes | {success} ", f"| yes | {float(success) + 0.1:.1f} ", 1)
    changed = "\n".join(lines[:at] + [edited] + lines[at + 1:])
    readme.write_text(changed)
    assert main(["report", "--check", "--root", str(copy)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out == [(f"README.md: block table-i-headline (from {TABLE}): line {at + 1} "
                    f"differs: committed '{edited}', generated '{lines[at]}'")]
    assert readme.read_text() == changed
    assert main(["report", "--root", str(copy)]) == 0
    assert readme.read_text() == text


def test_a_changed_figure_in_a_source_file_is_caught(copy, capsys):
    cells = json.loads((copy / TABLE).read_text())
    row = next(r for r in cells["rows"] if r["method"] == "hddqn" and not r["noise"])
    jerk = row["jerk_lat_rms"][0]
    row["jerk_lat_rms"][0] = jerk + 0.05
    (copy / TABLE).write_text(json.dumps(cells))
    committed = next(ln for ln in (copy / "README.md").read_text().split("\n")
                     if ln.startswith("| hDDQN (direct control) | no | "))
    assert committed.endswith(f" | {jerk:.2f} |")
    generated = committed[: -len(f"{jerk:.2f} |")] + f"{jerk + 0.05:.2f} |"
    assert main(["report", "--check", "--root", str(copy)]) == 1
    (line,) = capsys.readouterr().out.splitlines()
    assert line.endswith(f"committed '{committed}', generated '{generated}'")


def test_markers_without_a_pair_or_an_unknown_block_are_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "README.md").write_text("a\n<!-- report: table-i-headline from x.json -->\n| |\n")
    assert main(["report", "--check", "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == ("hrl-mujoco: error: README.md:2: report block 'table-i-headline' has no "
                   "'<!-- /report -->'\n")
    (tmp_path / "README.md").write_text("<!-- report: no-such from x.json -->\n<!-- /report -->\n")
    before = (tmp_path / "README.md").read_text()
    assert main(["report", "--root", str(tmp_path)]) == 2
    assert "unknown report block 'no-such'" in capsys.readouterr().err
    assert (tmp_path / "README.md").read_text() == before
    with pytest.raises(BlockError, match="without a begin marker"):
        find_blocks("<!-- /report -->")


def test_a_missing_source_file_is_one_line(tmp_path, capsys):
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    assert main(["report", "--check", "--root", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("hrl-mujoco: error: report: results/")


def test_markdown_table_keeps_an_empty_cell_one_space_wide():
    assert markdown_table(["", "a"], [[1, "x"]]) == "| | a |\n| --- | --- |\n| 1 | x |"


@pytest.fixture
def bench_copy(tmp_path):
    """benchmarks/README.md and the result files its blocks read, in a folder of their own."""
    for block in find_blocks((ROOT / "benchmarks/README.md").read_text()):
        for name in block.sources:
            (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(ROOT / name, tmp_path / name)
    (tmp_path / "benchmarks").mkdir(exist_ok=True)
    shutil.copy(ROOT / "benchmarks/README.md", tmp_path / "benchmarks/README.md")
    return tmp_path


def test_a_benchmark_target_verdict_is_computed_from_its_file(bench_copy, capsys):
    path = bench_copy / BENCH
    bench = json.loads(path.read_text())
    readme = bench_copy / "benchmarks/README.md"
    row = "| env over bare `mj_step` (`env_over_raw`) | {:.2f} | at least 0.75 | {} |"
    verdict = "met" if round(bench["env_over_raw"], 2) >= 0.75 else "not met"
    assert row.format(bench["env_over_raw"], verdict) in readme.read_text()
    for value, expected in ((0.7499, "not met"), (0.75, "met"), (0.91, "met")):
        bench["env_over_raw"] = value
        path.write_text(json.dumps(bench))
        assert main(["report", "--root", str(bench_copy)]) == 0
        assert row.format(value, expected) in readme.read_text()
        assert main(["report", "--check", "--root", str(bench_copy)]) == 0
    capsys.readouterr()
    bench["env_over_raw"] = 0.5
    path.write_text(json.dumps(bench))
    assert main(["report", "--check", "--root", str(bench_copy)]) == 1
    (line,) = capsys.readouterr().out.splitlines()
    assert line.startswith(f"benchmarks/README.md: block bench-speed (from {BENCH}): line ")
    assert line.endswith("generated '| env over bare `mj_step` (`env_over_raw`) | 0.50 | "
                         "at least 0.75 | not met |'")


def test_a_benchmark_file_names_what_made_it_under_its_table(bench_copy):
    text = " ".join((bench_copy / "benchmarks/README.md").read_text().split())
    bench = json.loads((bench_copy / BENCH).read_text())
    load = bench["provenance"]["machine"]["load_average_1min"]
    assert (f"`{BENCH}`: made by `hrl-mujoco bench --render --json {BENCH}` at "
            f"{bench['provenance']['code_version']} (MuJoCo "
            f"{bench['provenance']['libraries']['mujoco']}") in text
    assert f"1-minute load {load['start']:.1f} at the start and {load['end']:.1f} at the end" in text
    # A report made before the provenance record says that it has none.
    assert ("`results/pid/report.json` holds no record of the command, code version or machine "
            "that made it.") in text


def test_a_numerics_variant_lists_only_the_checks_that_pass_as_the_model_is(bench_copy):
    path = bench_copy / STEP_VARIANTS
    record = json.loads(path.read_text())
    readme = bench_copy / "benchmarks/README.md"
    cg = record["variants"]["cg"]
    cg.update(checks_passed=cg["checks"] - 1, checks_failing=["step_steer/0/t90_within_25pct"])
    path.write_text(json.dumps(record))
    assert main(["report", "--root", str(bench_copy)]) == 0
    row = next(ln for ln in readme.read_text().splitlines() if ln.startswith("| CG solver |"))
    assert row.endswith(f"| {cg['checks'] - 1}/{cg['checks']} (fails: "
                        "`step_steer/0/t90_within_25pct`) |")
    as_is = record["variants"]["as_is"]
    as_is.update(checks_passed=as_is["checks"] - 1,
                 checks_failing=["step_steer/0/t90_within_25pct"])
    path.write_text(json.dumps(record))
    assert main(["report", "--root", str(bench_copy)]) == 0
    text = readme.read_text()
    row = next(ln for ln in text.splitlines() if ln.startswith("| CG solver |"))
    assert row.endswith(f"| {cg['checks'] - 1}/{cg['checks']} |")
    assert ("quick checks failing as the model is: `step_steer/0/t90_within_25pct`"
            in " ".join(text.split()))


def test_the_sweep_blocks_read_the_sweep_csv(tmp_path):
    from hrl_mujoco.studies.report import (
        SWEEP_METHODS,
        SWEEP_RANDOMIZED,
        Sources,
        sweep_methods,
        sweep_randomized,
    )

    head = ("policy,tyre_friction,actuator_delay,success_rate,collision_rate,lane_invasion_rate,"
            "jerk_lat_rms\n")
    methods = ("rule,1.0,0.0,100.0,0.0,0.0,0.8\nrule,0.4,0.1,92.0,3.0,0.0,1.1\n"
               "agent,1.0,0.0,99.0,1.0,5.0,0.5\nagent,0.4,0.1,99.0,1.0,24.0,0.7\n")
    randomized = '"a, b",1.0,0.1,100.0,0.0,0.0,0.6\n"a, b",0.2,0.1,2.0,0.0,0.0,0.9\n'
    for name, body in ((SWEEP_METHODS, methods), (SWEEP_RANDOMIZED, randomized)):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(head + body)
    src = Sources(tmp_path)
    lines = sweep_methods(src).splitlines()
    assert lines[2] == "| rule | 92 to 100 | mu 0.4, delay 100 ms | 3 | 0 | 0.80 to 1.10 |"
    assert lines[3] == "| agent | 99 | - | 1 | 24 | 0.50 to 0.70 |"
    assert sweep_randomized(src).splitlines()[2] == "| a, b | 100 | 2 |"


def test_decisions_per_episode_span_each_methods_cells(tmp_path):
    from hrl_mujoco.studies.report import Sources, table_i_decisions

    def cell(method, decisions, seconds):
        return {"cell": {"method": method}, "metrics": {"mean_decisions": decisions,
                                                        "mean_episode_seconds": seconds}}
    (tmp_path / TABLE).parent.mkdir(parents=True)
    (tmp_path / TABLE).write_text(json.dumps({"cells": [
        cell("ddqn-pid", 6.0, 24.0), cell("ddqn-pid", 8.0, 24.0), cell("hddqn", 50.0, 25.0)]}))
    lines = table_i_decisions(Sources(tmp_path)).split("\n")
    assert lines[2:] == ["| ddqn-pid | 2 | 6.0 to 8.0 | 3.00 to 4.00 |",
                         "| hddqn | 1 | 50.0 | 0.50 |"]
