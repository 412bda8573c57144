"""The main job: what it says it does, its closing table, and a second run that reuses the first."""

import json

import pytest

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.pipeline import pipeline_report, run_pipeline, training_note


def test_the_training_note_says_the_running_figures_explore():
    note = training_note(100)
    assert note.startswith("the first 100 episodes are driven by the slot rule")
    assert "over the last 100 learning episodes, with exploration on" in note


def test_the_closing_report_is_a_table_of_both_policies_then_the_files():
    summary = {"wall_seconds": 123.4,
               "results": [{"policy": "hddqn-pid-lstm (training seed 0)", "success_rate": 99.5,
                            "collision_rate": 0.5, "lane_invasion_rate": 0.0, "episodes": 200,
                            "seed": 0},
                           {"policy": "slot-pid", "success_rate": 100.0, "collision_rate": 0.0,
                            "lane_invasion_rate": 0.0, "episodes": 200, "seed": 0}],
               "described_files": [("rollout.mp4", "the agent on seed 0")]}
    lines = pipeline_report(summary, "runs/default").splitlines()
    assert lines[0].startswith("results on 200 evaluation episodes (seeds 0-199)")
    assert lines[1].split() == ["success", "collision", "lane", "invasion"]
    assert lines[2].split()[-3:] == ["99.5%", "0.5%", "0.0%"]
    assert lines[2].startswith("  hddqn-pid-lstm (training seed 0)")
    assert lines[3].split() == ["slot-pid", "100.0%", "0.0%", "0.0%"]
    assert lines[4:] == ["files in runs/default:", "  rollout.mp4          the agent on seed 0",
                         "done in 123 s"]


@pytest.mark.slow
def test_a_second_run_reuses_the_trained_agent_and_says_so(tmp_path, backend):
    config = ScenarioConfig.from_overrides(time_limit=3.0)
    said = []
    first = run_pipeline(str(tmp_path), episodes=2, eval_episodes=1, quiet=True, config=config,
                         say=said.append)
    assert said[0] == f"training hddqn-pid-lstm in {tmp_path / 'train'}"
    assert [r["policy"] for r in first["results"]] == ["hddqn-pid-lstm (training seed 0)",
                                                       "slot-pid"]
    said.clear()
    second = run_pipeline(str(tmp_path), episodes=2, eval_episodes=1, quiet=True,
                          config=config, say=said.append)
    assert said[0].startswith(f"reusing the agent trained earlier in {tmp_path / 'train'} "
                              "(2 episodes, seed 0); to train afresh")
    assert second["results"] == first["results"]  # the same agent on the same episodes
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["results"] == second["results"]
    assert (tmp_path / "rollout.mp4").exists() and (tmp_path / "rollout_episode0.png").exists()
    with pytest.raises(UserError, match="holds a hddqn-pid-lstm agent trained with seed 0, "
                                        "not hddqn-pid-lstm with seed 1"):
        run_pipeline(str(tmp_path), episodes=2, eval_episodes=1, seed=1, quiet=True,
                     config=config)
