"""Training on CommonRoad scenario files: the same seed gives the same curve, the option count
comes from the env, resume and evaluation of the run, the reward terms, and bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from hrl_mujoco.agent.checkpoint import FILENAME
from hrl_mujoco.agent.dqn import DQNConfig, FlatDDQN, HierarchicalDDQN
from hrl_mujoco.agent.run_log import CSV_NAME
from hrl_mujoco.agent.scenario_training import train_scenarios
from hrl_mujoco.agent.training import TrainConfig, Trainer
from hrl_mujoco.cli import main
from hrl_mujoco.envs.commonroad.observation import OBS_SIZE
from hrl_mujoco.envs.commonroad.task import (
    OBS_SCALE,
    PLANNER_TERMS,
    REWARD_SETS,
    ScenarioRewards,
    ScenarioTaskEnv,
    step_rewards,
)
from hrl_mujoco.envs.config import ScenarioConfig

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
TUTORIAL = SET / "ZAM_Tutorial-1_1_T-1.xml"
US101 = SET / "USA_US101-3_3_T-1.xml"
FILES = [str(TUTORIAL), str(US101)]
SMALL = {"episodes": 5, "warmup_episodes": 2, "lstm_size": 8, "hidden": "8", "batch_size": 8,
         "buffer_size": 200, "updates_per_step": 2.0, "target_update_every": 5,
         "epsilon_decay": 0.5, "demo_margin": 0.8, "pretrain_updates": 5, "demo_batch": 4,
         "checkpoint_every": 3, "quiet": True}


def small(out: Path, **kw) -> TrainConfig:
    return TrainConfig(out=str(out), **{**SMALL, **kw})


def tensors(run: Path) -> dict[str, torch.Tensor]:
    ckpt = torch.load(run / FILENAME, weights_only=True)
    return {f"{lv}.{kind}.{k}": v for lv, level in ckpt["agent"]["levels"].items()
            for kind in ("online", "target") for k, v in level[kind].items()}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("scenario_run") / "run"
    train_scenarios(small(out), FILES)
    return out


# --- the reward terms and the option count (fast) -------------------------------------------

def test_reward_terms_known_answers():
    w = ScenarioRewards()
    option, planner = step_rewards(w, "goal", 10.0, 1.0, 0.0, 2.0, 100.0)
    assert option == {"progress": 50.0, "route": 50.0, "goal": 1000.0, "score": 0.0,
                      "collision": 0.0, "off_road": 0.0, "loss_of_control": 0.0}
    assert planner == {"time": -2.0, "comfort": -2.0, "collision": 0.0, "off_road": 0.0,
                       "loss_of_control": 0.0}
    option, planner = step_rewards(w, "physics", -1.0, math.inf, math.inf, 0.5, 1e6)
    assert option["progress"] == -5.0 and option["route"] == 0.0
    assert option["loss_of_control"] == planner["loss_of_control"] == -200.0
    assert planner["comfort"] == -100.0  # bounded
    option, planner = step_rewards(w, "collision", 0.0, 0.0, 1.0, 1.0, 0.0)
    assert option["route"] == -50.0 and option["collision"] == planner["collision"] == -200.0
    assert tuple(planner) == PLANNER_TERMS


def test_score_rewards_pay_the_score_and_penalise_only_at_fault_collisions():
    w = REWARD_SETS["score"]
    option, _ = step_rewards(w, "goal", 10.0, 0.0, 0.0, 1.0, 0.0, score=92.5, at_fault=None)
    assert option["goal"] == 0.0 and option["score"] == 925.0
    # Struck from behind by a replayed car: the score's partial progress, no penalty.
    option, planner = step_rewards(w, "collision", 0.0, 0.0, 0.0, 1.0, 0.0, score=40.0,
                                   at_fault=False)
    assert option["score"] == 400.0 and option["collision"] == planner["collision"] == 0.0
    option, planner = step_rewards(w, "collision", 0.0, 0.0, 0.0, 1.0, 0.0, score=0.0,
                                   at_fault=True)
    assert option["collision"] == planner["collision"] == -200.0
    # The default set penalises every collision and pays no score.
    option, _ = step_rewards(REWARD_SETS["terms"], "collision", 0.0, 0.0, 0.0, 1.0, 0.0,
                             score=40.0, at_fault=False)
    assert option["collision"] == -200.0 and option["score"] == 0.0


def test_score_rewards_end_the_episode_with_its_score():
    """A timeout on the tutorial file: the last step's score term is 10 times the record's."""
    config = ScenarioConfig.from_overrides(dynamics="kinematic", scenario_rewards="score")
    env = ScenarioTaskEnv(scenario=str(TUTORIAL), config=config)
    env.reset(seed=0)
    done, info = False, {}
    while not done:
        _, _, terminated, truncated, info = env.step((0, 2))  # keep the lane, slower
        done = terminated or truncated
        if not done:
            assert info["reward_terms"]["option"]["score"] == 0.0
    assert info["reward_terms"]["option"]["score"] == pytest.approx(
        10.0 * env._score_record()["score"])
    assert info["reward_terms"]["option"]["goal"] == 0.0


def test_agents_take_the_option_count():
    cfg = DQNConfig(lstm_size=8, hidden=(8,))
    agent = HierarchicalDDQN(OBS_SCALE, 3, cfg, n_options=3)
    h = torch.zeros(1, 3, len(OBS_SCALE))
    assert agent.levels["options"].online(h).shape == (1, 3)
    assert agent.levels["planner"].online(h, torch.zeros(1, 3)).shape == (1, 3)
    rng = np.random.default_rng(0)
    drawn = {agent.act(np.zeros((3, len(OBS_SCALE)), np.float32), 1.0, rng)[0]
             for _ in range(200)}
    assert drawn == {0, 1, 2}
    flat = FlatDDQN(OBS_SCALE, 3, cfg, n_options=3)
    assert flat.levels["flat"].online(h).shape == (1, 9)
    assert HierarchicalDDQN(OBS_SCALE, 3, cfg).levels["options"].online(h).shape == (1, 2)


def test_lane_change_trainer_reads_two_options_from_its_env(tmp_path):
    trainer = Trainer(TrainConfig(out=str(tmp_path / "lc"), quiet=True))
    assert trainer.n_options == 2
    trainer.env.close()


def test_task_env_reward_is_the_sum_of_its_terms():
    env = ScenarioTaskEnv(scenario=str(TUTORIAL))
    obs, info = env.reset(seed=0)
    assert obs.shape == (OBS_SIZE,) and info["reward_option"] == info["reward_planner"] == 0.0
    _, reward, _, _, info = env.step((0, 1))
    terms = info["reward_terms"]
    assert reward == pytest.approx(sum(terms["option"].values()) + sum(terms["planner"].values()))
    # ZAM_Tutorial: 22 m/s on a straight lane, a 1 s step drives about 22 m.
    assert 100.0 < terms["option"]["progress"] < 120.0
    assert terms["planner"]["time"] == pytest.approx(-info["step_duration"])


# --- bad input (fast: refused before any env is built) --------------------------------------

@pytest.mark.parametrize("extra, fragment", [
    (["--method", "hddqn"], "direct-control primitives"),
    (["--method", "hddqn-pid", "--controller", "mpc"], "MPC-tracked with --method hddqn-mpc-lstm"),
    (["--randomize", "tyre_friction=0.5:1"], "--randomize is not available"),
    (["--noise"], "observation noise is not available"),
])
def test_train_on_files_refuses_in_one_line(tmp_path, capsys, extra, fragment):
    out = tmp_path / "run"
    code = main(["train", "--scenario", str(TUTORIAL), "--episodes", "2", "--quiet",
                 "--out", str(out), *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2 and fragment in err and len(err.splitlines()) == 1
    assert err.startswith("hrl-mujoco: error: ")
    assert not out.exists()


# --- trainings (slow) -----------------------------------------------------------------------

@pytest.mark.slow
def test_same_seed_gives_the_same_curve_and_weights(run, tmp_path):
    again = tmp_path / "again"
    train_scenarios(small(again), FILES)
    assert (again / CSV_NAME).read_bytes() == (run / CSV_NAME).read_bytes()
    a, b = tensors(run), tensors(again)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    other = tmp_path / "other"
    train_scenarios(small(other, seed=1), FILES)
    assert (other / CSV_NAME).read_bytes() != (run / CSV_NAME).read_bytes()


@pytest.mark.slow
def test_run_records_files_options_and_draws_both_files(run):
    ckpt = torch.load(run / FILENAME, weights_only=True)
    assert ckpt["network"]["n_options"] == 3 and ckpt["obs_size"] == OBS_SIZE
    assert ckpt["scenario_ids"] == ["ZAM_Tutorial-1_1_T-1", "USA_US101-3_3_T-1"]
    assert json.loads((run / "config.json").read_text())["scenario_files"] == FILES
    options = ckpt["agent"]["levels"]["options"]["online"]
    assert options["head.2.weight"].shape[0] == 3
    rows = (run / CSV_NAME).read_text().splitlines()[1:]
    assert len(rows) == 5
    # the warm-start episodes are the rule's: both files end at the goal
    assert [r.split(",")[9] for r in rows[:2]] == ["goal", "goal"]


@pytest.mark.slow
def test_resume_equals_an_uninterrupted_run_and_refuses_other_files(run, tmp_path, capsys):
    part = tmp_path / "part"
    train_scenarios(small(part, episodes=3), FILES)
    train_scenarios(small(part, resume=True), FILES)
    assert (part / CSV_NAME).read_bytes() == (run / CSV_NAME).read_bytes()
    a, b = tensors(run), tensors(part)
    assert all(torch.equal(a[k], b[k]) for k in a)
    before = (part / FILENAME).read_bytes()
    code = main(["train", "--scenario", str(TUTORIAL), "--resume", "--out", str(part),
                 *[part for k, v in SMALL.items() if k != "quiet"
                   for part in (f"--{k.replace('_', '-')}", str(v))], "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "cannot be resumed on these files" in err
    assert (part / FILENAME).read_bytes() == before


@pytest.mark.slow
def test_evaluate_a_run_on_files_and_refuse_it_elsewhere(run, tmp_path, capsys):
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--scenario", ",".join(FILES), "--checkpoint", str(run),
                 "--episodes", "2", "--quiet", "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())
    assert metrics["method"] == "hddqn-pid-lstm (training seed 0)"
    assert len(metrics["per_episode"]) == 2
    assert {"scenario_id", "termination", "start_x", "start_y", "start_speed", "min_ttc_s",
            "min_thw_s"} <= set(metrics["per_episode"][0])
    capsys.readouterr()
    code = main(["evaluate", "--checkpoint", str(run), "--episodes", "1", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "trained on CommonRoad scenario files" in err


def test_a_run_trained_on_a_reduced_model_runs_on_the_model_asked_for(tmp_path):
    # The vehicle model is the evaluation's choice, MuJoCo (the default) included: a transfer
    # matrix's MuJoCo cells of a kinematic run are MuJoCo episodes.
    from hrl_mujoco.agent.policies import load_policy

    out = tmp_path / "kinematic_run"
    train_scenarios(small(out, episodes=2, warmup_episodes=1),
                    FILES, ScenarioConfig.from_overrides(dynamics="kinematic"))
    for asked in ("mujoco", "single_track", "kinematic"):
        config = ScenarioConfig.from_overrides(dynamics=asked)
        run_config = load_policy(str(out), config, scenario_files=True)[2]
        assert run_config.vehicle.dynamics == asked
        assert run_config.control.max_accel == config.control.max_accel  # its other fields
    records = tmp_path / "bench"
    assert main(["benchmark", "--scenario", str(US101), "--checkpoint", str(out), "--dynamics",
                 "mujoco,kinematic", "--traffic", "replay", "--workers", "1", "--out",
                 str(records), "--quiet"]) == 0
    with (records / "records.csv").open() as f:
        rows = [{k: v for k, v in r.items() if k != "dynamics"} for r in csv.DictReader(f)]
    assert len(rows) == 2 and rows[0] != rows[1]  # two models' episodes, not one model's twice
