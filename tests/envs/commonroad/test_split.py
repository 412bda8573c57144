"""The seeded split of a folder's scenario files by file name (hrl_mujoco/envs/commonroad/
split.py), and ``train`` / ``evaluate --split PART`` through the command line's main()."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.envs.commonroad.split import (
    PARTS,
    check_fractions,
    part_of,
    split_folder,
)

SET = Path(__file__).resolve().parents[3] / "mjcf_scenes" / "commonroad"
SMALL = ("ZAM_Tutorial-1_1_T-1.xml", "USA_US101-3_3_T-1.xml", "USA_US101-4_1_T-1.xml")
THIRDS = (0.34, 0.33, 0.33)


def _names(folder: Path, names) -> None:
    for name in names:
        (folder / name).write_text("")  # the split reads names only


def test_a_files_part_stays_when_files_are_added(tmp_path):
    _names(tmp_path, [f"A_{k}_T-1.xml" for k in range(40)])
    before = split_folder(tmp_path, seed=3)
    _names(tmp_path, [f"B_{k}_T-1.xml" for k in range(40)])
    after = split_folder(tmp_path, seed=3)
    for part in PARTS:
        assert set(before.parts[part]) <= set(after.parts[part])
    assert sum(len(after.parts[p]) for p in PARTS) == 80


def test_the_part_depends_on_the_name_and_the_seed_only():
    assert part_of("X_1_T-1.xml", 0) == part_of("X_1_T-1.xml.gz", 0) == part_of("X_1_T-1.XML", 0)
    names = [f"S_{k}.xml" for k in range(200)]
    assert [part_of(n, 0) for n in names] != [part_of(n, 1) for n in names]


def test_the_parts_follow_the_fractions(tmp_path):
    _names(tmp_path, [f"S_{k}.xml" for k in range(2000)])
    split = split_folder(tmp_path)
    for part, fraction in zip(PARTS, (0.70, 0.15, 0.15)):
        n = len(split.parts[part])
        assert abs(n - 2000 * fraction) < 4 * (2000 * fraction * (1 - fraction)) ** 0.5
    record = split.record("test")
    assert record["seed"] == 0 and record["part"] == "test"
    assert record["fractions"] == {"train": 0.70, "validation": 0.15, "test": 0.15}
    assert record["files"]["test"] == split.parts["test"] == sorted(split.parts["test"])


@pytest.mark.parametrize("fractions, problem", [((0.5, 0.5), "three numbers"),
                                                ((0.5, 0.6, -0.1), ">= 0"),
                                                ((0.5, 0.3, 0.3), "sum to 1.1"),
                                                (("a", "b", "c"), "three numbers")])
def test_bad_fractions_are_refused(fractions, problem):
    with pytest.raises(ValueError, match=problem):
        check_fractions(fractions)


def test_a_split_that_leaves_a_part_empty_is_refused(tmp_path):
    _names(tmp_path, ["only_one.xml"])
    with pytest.raises(ValueError, match="leaves .*empty"):
        split_folder(tmp_path)
    with pytest.raises(ValueError, match="not a folder"):
        split_folder(tmp_path / "only_one.xml")


def _three_part_folder(tmp_path: Path) -> tuple[Path, int]:
    """Three small committed files in a folder, and a split seed that puts one in each part
    at THIRDS (the rule is deterministic: the search finds the same seed every time)."""
    folder = tmp_path / "set"
    folder.mkdir()
    for name in SMALL:
        shutil.copy(SET / name, folder / name)
    for seed in range(200):
        try:
            split_folder(folder, seed, THIRDS)
        except ValueError:
            continue
        return folder, seed
    raise AssertionError("no seed puts one file in each part")


def _one_error_line(capsys, expect: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hrl-mujoco: error:") and expect in err[0]


@pytest.mark.parametrize("verb", ["train", "evaluate"])
@pytest.mark.parametrize("case, expect", [
    ("file", "--split needs --scenario FOLDER"),
    ("preset", "--split needs --scenario FOLDER"),
    ("empty", "leaves validation and test empty"),
    ("part", "--split 'tests' is not one of train, validation, test"),
    ("fractions", "sum to 1.5, not 1"),
    ("no_split", "--split-seed needs --split PART"),
])
def test_bad_splits_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, verb, case,
                                                           expect):
    folder = tmp_path / "set"
    folder.mkdir()
    for name in SMALL:
        shutil.copy(SET / name, folder / name)
    flags = {"file": ["--scenario", str(folder / SMALL[0]), "--split", "train"],
             "preset": ["--scenario", "paper", "--split", "train"],
             "empty": ["--scenario", str(folder), "--split", "train", "--split-fractions",
                       "1,0,0"],
             "part": ["--scenario", str(folder), "--split", "tests"],
             "fractions": ["--scenario", str(folder), "--split", "test",
                           "--split-fractions", "0.5,0.5,0.5"],
             "no_split": ["--scenario", str(folder), "--split-seed", "4"]}[case]
    out = tmp_path / "out"
    tail = (["--method", "hddqn-pid-lstm", "--episodes", "1", "--out", str(out)]
            if verb == "train" else ["--episodes", "1", "--json", str(out)])
    assert main([verb, *flags, *tail, "--quiet"]) == 2
    _one_error_line(capsys, expect)
    assert not out.exists()


def test_evaluate_drives_the_test_part_and_records_the_split(tmp_path, capsys):
    folder, seed = _three_part_folder(tmp_path)
    split = split_folder(folder, seed, THIRDS)
    out = tmp_path / "metrics.json"
    assert main(["evaluate", "--scenario", str(folder), "--split", "test", "--split-seed",
                 str(seed), "--split-fractions", "0.34,0.33,0.33", "--episodes", "2",
                 "--json", str(out), "--quiet"]) == 0
    metrics = json.loads(out.read_text())
    assert metrics["split"] == json.loads(json.dumps(split.record("test")))
    test_ids = {Path(n).name.removesuffix(".xml") for n in split.parts["test"]}
    assert {r["scenario_id"] for r in metrics["per_episode"]} == test_ids


def test_train_on_the_train_part_records_the_split(tmp_path, capsys):
    folder, seed = _three_part_folder(tmp_path)
    split = split_folder(folder, seed, THIRDS)
    out = tmp_path / "run"
    assert main(["train", "--method", "hddqn-pid-lstm", "--scenario", str(folder), "--split",
                 "train", "--split-seed", str(seed), "--split-fractions", "0.34,0.33,0.33",
                 "--episodes", "1", "--warmup-episodes", "1", "--out", str(out),
                 "--quiet"]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["split"]["part"] == "train" and config["split"]["seed"] == seed
    assert [Path(p).name for p in config["scenario_files"]] == split.parts["train"]
