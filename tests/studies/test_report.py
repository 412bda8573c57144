"""hrl-mujoco report: the published tables equal what the committed result files give."""

import json
import shutil
from pathlib import Path
from types import ModuleType

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.eval.doc_blocks import BlockError, find_blocks, markdown_table
from hrl_mujoco.studies.blocks import BlockSpec
from hrl_mujoco.studies.report import BLOCK_MODULES, BLOCKS, block_count, documents, registry
from hrl_mujoco.studies.table_blocks import TABLE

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


# Each block module's blocks: a study's published figures are made in its own module.
BLOCKS_BY_MODULE = {
    "table_blocks": {"table-i-headline", "table-i-intervals", "table-i-tracking",
                     "table-i-decisions", "table-i-claims", "table-i-verdicts", "cell-wall-times",
                     "ablations"},
    "pipeline_blocks": {"pipeline-closing", "evaluate-example"},
    "transfer_blocks": {"scenarios-headline", "scenarios-rule", "transfer-trained",
                        "transfer-comparisons"},
    "sweep_blocks": {"sweep-methods", "sweep-randomized"},
    "mpc_blocks": {"mpc-tracking", "mpc-headline", "mpc-comparison", "mpc-targets",
                   "mpc-solve-times", "mpc-noise", "mpc-bench-runs", "mpc-curved",
                   "realtime-factors"},
    "tuning_blocks": {"pid-tuning", "pid-slot-rule", "tune-pid-time"},
    "vehicle_check_blocks": {"vehicle-checks"},
    "bench_blocks": {"bench-speed", "bench-render", "train-bench", "tyre-assist-cost",
                     "step-profile", "step-variants", "vector-env", "startup-eval"},
    "commonroad_blocks": {"commonroad-speed", "commonroad-models", "commonroad-feasibility",
                          "commonroad-crime"},
    "design_blocks": {"design-wheels", "design-costs"},
    "benchmark_blocks": {"benchmark-set", "benchmark-bsd", "planner-headline", "scenario-set-speed"},
    "learning_blocks": {"learning-headline", "scenario-train-bench"},
    "reproducibility_blocks": {"kernel-cost", "reproducibility-libraries", "reproducibility-kernels",
                               "reproducibility-kernel-evaluations", "reproducibility-tune-pid"},
}


def test_the_registry_is_the_block_modules_blocks():
    by_module = {m.__name__.removeprefix("hrl_mujoco.studies."): set(m.BLOCKS)
                 for m in BLOCK_MODULES}
    assert by_module == BLOCKS_BY_MODULE
    assert set(BLOCKS) == set().union(*BLOCKS_BY_MODULE.values())
    assert len(BLOCKS) == 54
    # The committed documents hold one block more than the registry: docs/mpc.md and results/mpc/report.md both show
    # table-i-tracking.
    assert block_count(ROOT) == 55


def test_a_block_name_two_modules_define_is_an_error():
    spec = BlockSpec(("a.json",), lambda src: "")
    first, second = ModuleType("first_blocks"), ModuleType("second_blocks")
    first.BLOCKS, second.BLOCKS = {"x": spec, "y": spec}, {"z": spec, "x": spec}
    with pytest.raises(ValueError, match="'x' is defined in both first_blocks and second_blocks"):
        registry((first, second))
    second.BLOCKS = {"z": spec}
    assert registry((first, second)) == {"x": spec, "y": spec, "z": spec}
