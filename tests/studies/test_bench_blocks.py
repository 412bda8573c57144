"""benchmarks/README.md's blocks (hrl_mujoco/studies/bench_blocks.py): each target judged from its
file, each file's maker named, the numerics variants' failing checks."""

import json
import shutil
from pathlib import Path

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.eval.doc_blocks import find_blocks
from hrl_mujoco.studies.bench_blocks import BENCH, STEP_VARIANTS

ROOT = Path(__file__).resolve().parents[2]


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
