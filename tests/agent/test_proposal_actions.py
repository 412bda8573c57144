"""The agent's proposal actions (agent/proposal_actions.py): what an action drives, the
planner's demonstrations among them, a run trained with them and its evaluation, bad input."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from hrl_mujoco.agent.commonroad_planner import REPLAN_PERIOD, planner_config
from hrl_mujoco.agent.planner_speed import FollowLaw
from hrl_mujoco.agent.policies import load_policy
from hrl_mujoco.agent.proposal_actions import (
    SPEED_LEVELS,
    LevelsPlanner,
    PlannerDemoPolicy,
    ProposalPolicy,
    ProposalTaskEnv,
    proposal_step,
)
from hrl_mujoco.agent.scenario_training import train_scenarios
from hrl_mujoco.agent.training import TrainConfig
from hrl_mujoco.cli import main
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.commonroad_study import run_episode

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
TUTORIAL = str(SET / "ZAM_Tutorial-1_1_T-1.xml")
US101 = str(SET / "USA_US101-3_3_T-1.xml")


def env_of(cls, file: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cls(scenario=file, config=planner_config(ScenarioConfig()))


def test_an_action_is_a_lane_and_a_speed_level_under_the_law():
    env = env_of(CommonRoadEnv, US101)
    env.reset(seed=0)
    go, stop = proposal_step(env, 0, 0), proposal_step(env, 0, 2)
    assert isinstance(go.speed_law, FollowLaw) and go.time_bound == REPLAN_PERIOD
    assert go.lanelet == stop.lanelet == env.lanelet
    assert stop.target_speed == 0.0
    ease = proposal_step(env, 0, 1)
    assert ease.target_speed == pytest.approx(go.target_speed * SPEED_LEVELS[1] / SPEED_LEVELS[0])
    for option, side in ((1, "left"), (2, "right")):
        beside = env.adjacent(side)
        step = proposal_step(env, option, 1)
        # The lane beside where there is one, else the ego's own (option 0).
        assert step.lanelet == (beside if beside is not None else env.lanelet)
        assert env.decision[0] == (option if beside is not None else 0)


def test_the_demonstrations_drive_what_the_levels_planner_drives():
    """A warm-start episode (the planner's choice as an action of ProposalTaskEnv) is the
    benchmark's pdm-planner-levels episode, and it reaches the tutorial's goal."""
    task = env_of(ProposalTaskEnv, TUTORIAL)
    demo = run_episode(task, 0, PlannerDemoPolicy(task))
    plain = run_episode(env_of(CommonRoadEnv, TUTORIAL), 0, LevelsPlanner())
    assert demo["termination"] == plain["termination"] == "goal"
    assert demo["steps"] == plain["steps"]
    assert demo["time_s"] == plain["time_s"] and demo["score"] == plain["score"]


def test_a_run_with_proposal_actions_trains_and_evaluates_as_it_trained(tmp_path):
    out = tmp_path / "run"
    a = TrainConfig(out=str(out), actions="proposals", episodes=3, warmup_episodes=1,
                    lstm_size=8, hidden="8", batch_size=4, buffer_size=200,
                    demo_margin=0.8, pretrain_updates=2, demo_batch=2, quiet=True)
    train_scenarios(a, [TUTORIAL])
    config = json.loads((out / "config.json").read_text())
    assert config["args"]["actions"] == "proposals"
    assert config["env_overrides"]["max_accel"] == planner_config(ScenarioConfig()).control.max_accel
    _, policy, run_config = load_policy(str(out), ScenarioConfig(), scenario_files=True)
    assert isinstance(policy, ProposalPolicy) and policy.plans
    assert run_config.control.max_accel == planner_config(ScenarioConfig()).control.max_accel
    env = env_of(CommonRoadEnv, TUTORIAL)
    first = run_episode(env, 0, policy)
    assert first == run_episode(env, 0, policy)  # greedy: the same episode again


def test_proposal_actions_are_refused_in_the_lane_change_env(tmp_path, capsys):
    code = main(["train", "--actions", "proposals", "--episodes", "2", "--quiet",
                 "--out", str(tmp_path / "lc")])
    assert code == 2
    assert "--actions proposals is for scenario files" in capsys.readouterr().err
    assert not (tmp_path / "lc").exists()


def test_the_mpc_tracked_agent_trains_on_files_and_runs_with_its_mpc(tmp_path):
    out = tmp_path / "mpc"
    a = TrainConfig(out=str(out), method="hddqn-mpc-lstm", actions="proposals", episodes=2,
                    warmup_episodes=1, lstm_size=8, hidden="8", batch_size=4, buffer_size=200,
                    quiet=True)
    train_scenarios(a, [TUTORIAL])
    assert json.loads((out / "config.json").read_text())["env_overrides"]["controller"] == "mpc"
    _, policy, run_config = load_policy(str(out), ScenarioConfig(), scenario_files=True)
    assert run_config.control.controller == "mpc"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=TUTORIAL, config=run_config)
    assert run_episode(env, 0, policy)["controller"] == "mpc"
