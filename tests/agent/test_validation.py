"""``train --validate-every K``: the row's figures, the log's resume, a run's validation.csv
(the greedy policy of evaluate --checkpoint, the training curve unmoved), its exact resume
after a stop during a validation, and bad input."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hrl_mujoco.agent import validation
from hrl_mujoco.agent.checkpoint import FILENAME
from hrl_mujoco.agent.run_log import CSV_NAME
from hrl_mujoco.agent.training_config import available_cores
from hrl_mujoco.agent.validation import COLUMNS, VALIDATION_CSV, ValidationLog, validation_row
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.interrupts import Interrupted
from hrl_mujoco.cli import main

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
# The folder's split with seed 0 and these fractions: train ZAM_Tutorial-1_1 and
# USA_US101-3_3; validation DEU_A9-3_1, USA_US101-4_1 and ZAM_Merge-1_1.
SPLIT = ["--scenario", str(SET), "--split", "train", "--split-seed", "0",
         "--split-fractions", "0.34,0.33,0.33"]
SMALL = ["--episodes", "8", "--warmup-episodes", "2", "--lstm-size", "8", "--hidden", "8",
         "--batch-size", "8", "--buffer-size", "500", "--epsilon-decay", "0.7",
         "--checkpoint-every", "4", "--quiet"]
VALIDATION_IDS = ["DEU_A9-3_1_T-1", "USA_US101-4_1_T-1", "ZAM_Merge-1_1_T-1"]


def train(out: Path, *extra: str) -> int:
    return main(["train", *SPLIT, *SMALL, "--out", str(out), *extra])


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same small run with and without validation every 3 episodes."""
    root = tmp_path_factory.mktemp("validation")
    assert train(root / "plain") == 0
    assert train(root / "validated", "--validate-every", "3") == 0
    return root


# --- the row and the log (fast) ---------------------------------------------------------------

def test_row_counts_endings_and_averages_scores():
    records = [{"termination": "goal", "at_fault": None, "score": 90.0},
               {"termination": "collision", "at_fault": True, "score": 0.0},
               {"termination": "collision", "at_fault": False, "score": 30.0},
               {"termination": "physics", "at_fault": None, "score": 0.0},
               {"termination": "timeout", "at_fault": None, "score": 40.0}]
    row = validation_row(12, records)
    assert row == {"episode": 12, "files": 5, "goals": 1, "collisions": 2,
                   "at_fault_collisions": 1, "off_road": 0, "loss_of_control": 1,
                   "timeouts": 1, "mean_score": 32.0}
    assert tuple(row) == COLUMNS


def test_log_keeps_the_rows_up_to_the_checkpoints_validation(tmp_path):
    log = ValidationLog(tmp_path, 0)
    for episode in (3, 6, 9):
        log.row({**validation_row(episode, []), "mean_score": float(episode)})
    ValidationLog(tmp_path, 6)
    lines = (tmp_path / VALIDATION_CSV).read_text().splitlines()
    assert [ln.split(",")[0] for ln in lines[1:]] == ["3", "6"]
    assert lines[2].endswith(",6.0")
    with pytest.raises(UserError, match="no row at episode 9"):
        ValidationLog(tmp_path, 9)
    (tmp_path / VALIDATION_CSV).unlink()
    with pytest.raises(UserError, match="validation log is missing"):
        ValidationLog(tmp_path, 6)


@pytest.mark.parametrize("extra", [["--scenario", str(SET)],
                                   ["--scenario", str(SET / "ZAM_Tutorial-1_1_T-1.xml")], []])
def test_validate_every_without_split_train_is_refused_in_one_line(tmp_path, capsys, extra):
    out = tmp_path / "run"
    code = main(["train", *extra, "--episodes", "2", "--quiet", "--validate-every", "1",
                 "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "--validate-every needs --scenario FOLDER --split train" in err and not out.exists()


# --- trainings ------------------------------------------------------------------------------

def test_validation_rows_and_an_unmoved_training_curve(runs):
    validated = runs / "validated"
    assert (validated / CSV_NAME).read_bytes() == (runs / "plain" / CSV_NAME).read_bytes()
    lines = (validated / VALIDATION_CSV).read_text().splitlines()
    assert lines[0] == ",".join(COLUMNS)
    rows = [dict(zip(COLUMNS, ln.split(","))) for ln in lines[1:]]
    assert [r["episode"] for r in rows] == ["3", "6"]
    for r in rows:
        assert r["files"] == "3"
        ends = sum(int(r[k]) for k in ("goals", "collisions", "off_road", "loss_of_control",
                                       "timeouts"))
        assert ends == 3 and int(r["at_fault_collisions"]) <= int(r["collisions"])
        assert 0.0 <= float(r["mean_score"]) <= 100.0
    import torch

    ckpt = torch.load(validated / FILENAME, weights_only=True)
    assert ckpt["validation_ids"] == VALIDATION_IDS and ckpt["progress"]["validated_at"] == 6


def evaluated_mean_score(run: Path) -> float:
    """evaluate --checkpoint's mean planning score of the run's networks on the validation
    files, file j with seed j."""
    from hrl_mujoco.agent.greedy import load_checkpoint_policy
    from hrl_mujoco.envs.config import ScenarioConfig
    from hrl_mujoco.studies.commonroad_study import evaluate_scenarios

    policy = load_checkpoint_policy(run)
    scores = [evaluate_scenarios(str(SET / f"{name}.xml"), 1, j, ScenarioConfig(),
                                 progress=False, policy=policy)["per_episode"][0]["score"]
              for j, name in enumerate(VALIDATION_IDS)]
    return math.fsum(scores) / len(scores)


@pytest.mark.filterwarnings("ignore:scenario file")
def test_validation_is_the_greedy_policy_evaluate_drives(tmp_path):
    """With K = the run's length the last row is the final networks' greedy episodes."""
    out = tmp_path / "run"
    assert train(out, "--validate-every", "8") == 0
    row = (out / VALIDATION_CSV).read_text().splitlines()[-1].split(",")
    assert row[0] == "8" and float(row[-1]) == pytest.approx(evaluated_mean_score(out),
                                                             abs=1e-9)


@pytest.mark.filterwarnings("ignore:scenario file")
@pytest.mark.skipif(available_cores() < 2, reason="needs 2 cores")
def test_workers_validate_as_the_main_process_does(tmp_path):
    """With --num-envs 2 the files are spread over the workers: rows where the rounds pass
    a multiple of K, the last one evaluate --checkpoint's score of the final networks."""
    out = tmp_path / "run"
    assert train(out, "--validate-every", "3", "--num-envs", "2", "--episodes", "10") == 0
    lines = (out / VALIDATION_CSV).read_text().splitlines()
    # rounds [0, 2) [2, 4) [4, 6) [6, 8) [8, 10): they pass 3, 6 and 9 at 4, 6 and 10
    assert [ln.split(",")[0] for ln in lines[1:]] == ["4", "6", "10"]
    last = lines[-1].split(",")
    assert float(last[-1]) == pytest.approx(evaluated_mean_score(out), abs=1e-9)


def test_stop_during_a_validation_resumes_to_the_same_log(runs, tmp_path, monkeypatch):
    calls = {"n": 0}
    drive = validation.Validator.drive

    def stopped_in_the_second(self, policy):
        calls["n"] += 1
        if calls["n"] == 2:
            raise Interrupted(15)
        return drive(self, policy)

    monkeypatch.setattr(validation.Validator, "drive", stopped_in_the_second)
    part = tmp_path / "part"
    assert train(part, "--validate-every", "3") == 143
    assert len((part / VALIDATION_CSV).read_text().splitlines()) == 2  # header, episode 3
    monkeypatch.setattr(validation.Validator, "drive", drive)
    assert train(part, "--validate-every", "3", "--resume") == 0
    validated = runs / "validated"
    for name in (VALIDATION_CSV, CSV_NAME):
        assert (part / name).read_bytes() == (validated / name).read_bytes()


def test_plot_curves_adds_the_validation_panel(runs, tmp_path, monkeypatch):
    """results/commonroad/learning/plot_curves.py on a committed run's log, with and without
    a validation.csv (this file's run's) beside it."""
    import importlib.util
    import shutil
    import struct

    root = Path(__file__).resolve().parents[2]
    learning = root / "results" / "commonroad" / "learning"
    spec = importlib.util.spec_from_file_location("plot_curves", learning / "plot_curves.py")
    plot_curves = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(plot_curves)
    monkeypatch.chdir(root)  # the baselines' records are named from the repository's root

    def width(folder: Path) -> int:
        assert plot_curves.main(str(folder)) == 0
        return struct.unpack(">I", (folder / "learning_curves.png").read_bytes()[16:20])[0]

    folder = tmp_path / "learning"
    (folder / "seed_0").mkdir(parents=True)
    for name in ("progress.csv", "config.json"):
        shutil.copy(learning / "seed_0" / name, folder / "seed_0" / name)
    alone = width(folder)
    shutil.copy(runs / "validated" / VALIDATION_CSV, folder / "seed_0" / VALIDATION_CSV)
    assert width(folder) > alone  # a second panel: the mean score


def test_best_checkpoint_is_the_best_validations(runs):
    """best.pt holds the networks of the row with the highest mean score (the earliest of
    equals); summary.json names it; evaluate --checkpoint best.pt drives those networks."""
    import json

    import torch

    validated = runs / "validated"
    rows = [ln.split(",") for ln in (validated / VALIDATION_CSV).read_text().splitlines()[1:]]
    scores = [float(r[-1]) for r in rows]
    best_row = rows[scores.index(max(scores))]
    best = torch.load(validated / "best.pt", weights_only=True)
    assert best["episode"] == int(best_row[0])
    assert best["progress"]["best_validation"] == {"episode": int(best_row[0]),
                                                   "mean_score": max(scores)}
    final = torch.load(validated / FILENAME, weights_only=True)
    assert final["progress"]["best_validation"] == best["progress"]["best_validation"]
    summary = json.loads((validated / "summary.json").read_text())
    assert summary["best_validation"]["episode"] == int(best_row[0])
    assert summary["best_validation"]["checkpoint"] == "best.pt"
    assert not (runs / "plain" / "best.pt").exists()


@pytest.mark.filterwarnings("ignore:scenario file")
def test_best_checkpoint_drives_its_validation_score(tmp_path):
    """A best.pt from an earlier validation than the last scores what its row says."""
    out = tmp_path / "run"
    assert train(out, "--validate-every", "2") == 0
    import json

    best = json.loads((out / "summary.json").read_text())["best_validation"]
    assert best["mean_score"] == pytest.approx(evaluated_mean_score(out / "best.pt"), abs=1e-9)
