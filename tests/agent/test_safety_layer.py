"""The safety layer of a proposal-action agent (agent/safety_layer.py): the agents' ranked
actions, the choice of the first safe one, an episode through it, and bad input."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from hrl_mujoco.agent import safety_layer
from hrl_mujoco.agent.commonroad_planner import planner_config
from hrl_mujoco.agent.dqn import DQNConfig, make_agent
from hrl_mujoco.agent.policies import load_policy
from hrl_mujoco.agent.proposal_actions import ProposalPolicy
from hrl_mujoco.agent.safety_layer import LABEL, safe_action, safe_actions
from hrl_mujoco.agent.scenario_training import train_scenarios
from hrl_mujoco.agent.training import TrainConfig
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.cli import main
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.commonroad_study import run_episode

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
TUTORIAL = str(SET / "ZAM_Tutorial-1_1_T-1.xml")
US101 = str(SET / "USA_US101-3_3_T-1.xml")
SMALL = {"lstm_size": 8, "hidden": "8", "batch_size": 4, "buffer_size": 200, "quiet": True}


def env_of(file: str) -> CommonRoadEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=file, config=planner_config(ScenarioConfig()))
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("hierarchical", [True, False])
def test_ranked_actions_are_all_nine_with_the_greedy_one_first(hierarchical):
    import torch

    torch.manual_seed(0)
    agent = make_agent(hierarchical, np.ones(5), 3, DQNConfig(lstm_size=8, hidden=(8,)),
                       trainable=False, n_options=3)
    rng = np.random.default_rng(0)
    for _ in range(5):
        history = rng.normal(size=(3, 5)).astype(np.float32)
        ranked = agent.ranked(history)
        assert sorted(ranked) == [(o, c) for o in range(3) for c in range(3)]
        assert ranked[0] == agent.act(history, 0.0, rng)


def test_the_first_safe_ranked_action_is_driven(monkeypatch):
    env = env_of(US101)
    ranked = [(0, 0), (1, 2), (0, 1), (0, 2)]
    monkeypatch.setattr(safety_layer, "safe_actions", lambda env: {(0, 1)})
    assert safe_action(env, ranked) == (0, 1)
    # option 1 is checked as the lane it drives: the left one, or the ego's where it is absent
    left = env.option_lane(1)[0]
    monkeypatch.setattr(safety_layer, "safe_actions", lambda env: {(left, 2), (0, 1)})
    assert safe_action(env, ranked) == (1, 2)
    monkeypatch.setattr(safety_layer, "safe_actions", lambda env: set())
    assert safe_action(env, ranked) == (0, 0)  # none safe: the greedy one


def test_safe_actions_are_the_forecasts_without_a_zero_multiplier():
    """On the tutorial's empty road at the start every proposal is safe; each safe pair is a
    lane the planner proposes at one of the three levels."""
    env = env_of(TUTORIAL)
    safe = safe_actions(env)
    assert safe and all(0 <= o < 3 and 0 <= c < 3 for o, c in safe)
    assert {c for o, c in safe if o == 0} == {0, 1, 2}


def test_an_episode_through_the_layer_is_labelled_and_repeats(tmp_path):
    out = tmp_path / "run"
    train_scenarios(TrainConfig(out=str(out), actions="proposals", episodes=2,
                                warmup_episodes=1, demo_margin=0.8, pretrain_updates=2,
                                demo_batch=2, **SMALL), [TUTORIAL])
    label, policy, _ = load_policy(str(out), ScenarioConfig(), scenario_files=True,
                                   safety_layer=True)
    assert label.endswith(f" + {LABEL}") and isinstance(policy, ProposalPolicy)
    env = env_of(TUTORIAL)
    first = run_episode(env, 0, policy)
    assert first == run_episode(env, 0, policy)
    assert first["termination"] == "goal"


def test_a_run_with_the_envs_own_actions_is_refused(tmp_path):
    out = tmp_path / "waypoints"
    train_scenarios(TrainConfig(out=str(out), episodes=2, warmup_episodes=1, **SMALL),
                    [TUTORIAL])
    with pytest.raises(UserError, match="trained with the env's own actions"):
        load_policy(str(out), ScenarioConfig(), scenario_files=True, safety_layer=True)
    with pytest.raises(UserError, match="--safety-layer is for a run trained"):
        load_policy("sb3:policy.zip", ScenarioConfig(), scenario_files=True, safety_layer=True)


@pytest.mark.parametrize("verb", [["benchmark", "--out", "OUT"], ["evaluate"],
                                  ["render", "--out", "OUT.mp4"]])
def test_the_flag_without_a_checkpoint_is_one_line(verb, tmp_path, capsys):
    args = [a.replace("OUT", str(tmp_path / "b")) for a in verb]
    code = main([*args, "--scenario", TUTORIAL, "--safety-layer", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "--safety-layer needs" in err
    assert not (tmp_path / "b").exists() and not (tmp_path / "b.mp4").exists()


def test_render_drives_a_run_through_the_layer(tmp_path):
    """render --scenario --checkpoint RUN --safety-layer: the episode evaluate records."""
    import json

    run = tmp_path / "run"
    train_scenarios(TrainConfig(out=str(run), actions="proposals", episodes=2,
                                warmup_episodes=1, demo_margin=0.8, pretrain_updates=2,
                                demo_batch=2, **SMALL), [TUTORIAL])
    video, record = tmp_path / "v.mp4", tmp_path / "v.json"
    assert main(["render", "--scenario", TUTORIAL, "--checkpoint", str(run), "--safety-layer",
                 "--width", "64", "--height", "48", "--quiet", "--out", str(video),
                 "--json", str(record)]) == 0
    episode = json.loads(record.read_text())["episodes"][0]
    assert video.exists() and episode["termination"] == "goal"
