"""``train --num-envs N``: the rounds, one seed one curve whatever the workers' timing, the
warm start as one episode at a time, exact resume after a stop mid-round, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from hrl_mujoco.agent import parallel_rollouts
from hrl_mujoco.agent.checkpoint import FILENAME
from hrl_mujoco.agent.parallel_rollouts import training_rounds
from hrl_mujoco.agent.run_log import CSV_NAME
from hrl_mujoco.agent.scenario_training import train_scenarios
from hrl_mujoco.agent.training import TrainConfig
from hrl_mujoco.agent.training_config import available_cores
from hrl_mujoco.base.interrupts import Interrupted
from hrl_mujoco.cli import main

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
FILES = [str(SET / "ZAM_Tutorial-1_1_T-1.xml"), str(SET / "ZAM_Merge-1_1_T-1.xml")]
SMALL = {"episodes": 9, "warmup_episodes": 3, "lstm_size": 8, "hidden": "8", "batch_size": 8,
         "buffer_size": 500, "updates_per_step": 1.0, "target_update_every": 5,
         "epsilon_decay": 0.7, "checkpoint_every": 4, "quiet": True}
pytestmark = pytest.mark.skipif(available_cores() < 2, reason="needs 2 cores")


def small(out: Path, **kw) -> TrainConfig:
    return TrainConfig(out=str(out), **{**SMALL, **kw})


def tensors(run: Path) -> dict[str, torch.Tensor]:
    ckpt = torch.load(run / FILENAME, weights_only=True)
    return {f"{lv}.{kind}.{k}": v for lv, level in ckpt["agent"]["levels"].items()
            for kind in ("online", "target") for k, v in level[kind].items()}


def rows(run: Path) -> list[str]:
    return (run / CSV_NAME).read_text().splitlines()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same small run with one episode at a time and with two workers."""
    root = tmp_path_factory.mktemp("parallel")
    train_scenarios(small(root / "n1"), FILES)
    train_scenarios(small(root / "n2", num_envs=2), FILES)
    return root


# --- the rounds (fast) ----------------------------------------------------------------------

def test_rounds_keep_the_warm_start_apart_and_restart_on_their_grid():
    assert [list(r) for r in training_rounds(0, 10, 2, 3)] == [
        [0, 1], [2], [3, 4], [5, 6], [7, 8], [9]]
    assert [list(r) for r in training_rounds(0, 7, 4, 0)] == [[0, 1, 2, 3], [4, 5, 6]]
    whole = list(training_rounds(0, 20, 3, 5))
    for k, r in enumerate(whole):  # resumed at any round's end: the same rounds after it
        assert list(training_rounds(r.stop, 20, 3, 5)) == whole[k + 1:]
    assert [e for r in whole for e in r] == list(range(20))
    assert list(training_rounds(5, 5, 2, 3)) == []


@pytest.mark.parametrize("value", ["0", str(available_cores() + 1)])
def test_num_envs_out_of_range_is_refused_in_one_line(tmp_path, capsys, value):
    out = tmp_path / "run"
    code = main(["train", "--scenario", FILES[0], "--episodes", "2", "--quiet",
                 "--num-envs", value, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert f"--num-envs must be in 1..{available_cores()}" in err and not out.exists()


# --- trainings with workers ----------------------------------------------------------------

def test_two_workers_same_seed_same_curve_and_weights(runs, tmp_path):
    again = tmp_path / "again"
    train_scenarios(small(again, num_envs=2), FILES)
    assert (again / CSV_NAME).read_bytes() == (runs / "n2" / CSV_NAME).read_bytes()
    a, b = tensors(runs / "n2"), tensors(again)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    config = json.loads((again / "config.json").read_text())
    assert config["args"]["num_envs"] == 2


def test_two_workers_differ_from_one_only_after_the_warm_start(runs):
    one, two = rows(runs / "n1"), rows(runs / "n2")
    assert len(one) == len(two) == 1 + SMALL["episodes"]
    warm = 1 + SMALL["warmup_episodes"]
    assert one[:warm] == two[:warm]  # the rule's episodes: the same, whoever plays them
    assert one[warm:] != two[warm:]  # then each round acts with the round's networks
    # the same env seeds and epsilons, episode by episode
    column = one[0].split(",").index
    for a, b in zip(one[1:], two[1:]):
        a, b = a.split(","), b.split(",")
        assert a[column("env_seed")] == b[column("env_seed")]
        assert a[column("epsilon")] == b[column("epsilon")]


def test_stop_mid_round_saves_the_last_whole_round_and_resumes_exactly(runs, tmp_path,
                                                                        monkeypatch):
    calls = {"n": 0}
    play = parallel_rollouts.RolloutWorkers.play

    def stopped_in_the_fifth_round(self, state, jobs):
        calls["n"] += 1
        if calls["n"] == 5:  # rounds [0,2) [2,3) [3,5) [5,7), then a stop during [7,9)
            raise Interrupted(15)
        return play(self, state, jobs)

    monkeypatch.setattr(parallel_rollouts.RolloutWorkers, "play", stopped_in_the_fifth_round)
    part = tmp_path / "part"
    with pytest.raises(Interrupted):
        train_scenarios(small(part, num_envs=2), FILES)
    assert torch.load(part / FILENAME, weights_only=True)["episode"] == 7
    assert len(rows(part)) == 1 + 7
    monkeypatch.setattr(parallel_rollouts.RolloutWorkers, "play", play)
    train_scenarios(small(part, num_envs=2, resume=True), FILES)
    assert (part / CSV_NAME).read_bytes() == (runs / "n2" / CSV_NAME).read_bytes()
    a, b = tensors(runs / "n2"), tensors(part)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_lane_change_trains_with_workers_too(tmp_path):
    """The lane change's env and drawn conditions in the workers: its warm start as one
    episode at a time."""
    from hrl_mujoco.agent.training import train

    config = {**SMALL, "method": "hddqn-pid", "episodes": 4, "warmup_episodes": 2,
              "randomize": ["tyre_friction=0.6:1.0"]}
    train(TrainConfig(out=str(tmp_path / "n1"), **config))
    train(TrainConfig(out=str(tmp_path / "n2"), num_envs=2, **config))
    one, two = rows(tmp_path / "n1"), rows(tmp_path / "n2")
    assert one[:3] == two[:3] and len(two) == 5


@pytest.mark.slow
def test_ctrl_c_to_the_process_group_saves_a_whole_round_and_resumes_exactly(runs, tmp_path):
    """A real SIGINT to the command and its workers (as Ctrl-C in a terminal sends it)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    flags = [f"--{k.replace('_', '-')}" if v is True else f"--{k.replace('_', '-')}={v}"
             for k, v in SMALL.items()]
    command = [sys.executable, "-m", "hrl_mujoco.cli", "train", "--scenario", ",".join(FILES),
               *flags, "--num-envs", "2", "--out", str(out)]
    proc = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / CSV_NAME).exists() and len(rows(out)) > 1 + SMALL["warmup_episodes"]:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run ended before the signal")
    assert proc.returncode == 130, err
    saved = torch.load(out / FILENAME, weights_only=True)["episode"]
    assert saved in {r.stop for r in training_rounds(0, SMALL["episodes"], 2,
                                                     SMALL["warmup_episodes"])}
    assert len(rows(out)) == 1 + saved
    subprocess.run([*command, "--resume"], check=True, capture_output=True)
    assert (out / CSV_NAME).read_bytes() == (runs / "n2" / CSV_NAME).read_bytes()
