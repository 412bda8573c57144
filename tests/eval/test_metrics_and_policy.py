"""Episode metrics against known answers, and the slot-based rule policy's performance."""

import pytest

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.eval.metrics import EpisodeResult, aggregate
from hrl_mujoco.studies.evaluation import evaluate


def result(success=False, collision=False, invasion=False, reward=0.0, seconds=20.0):
    return EpisodeResult(success, collision, invasion, reward, reward, 0.0, seconds, 5,
                         "success" if success else "collision" if collision else "timeout")


def test_aggregate_rates_are_percent():
    results = [result(success=True, reward=100.0), result(collision=True, reward=-100.0),
               result(invasion=True, success=True, reward=30.0), result(seconds=40.0)]
    m = aggregate(results, wall_seconds=1.5)
    assert m["success_rate"] == 50.0 and m["collision_rate"] == 25.0
    assert m["lane_invasion_rate"] == 25.0
    assert m["total_average_reward"] == pytest.approx(7.5)
    assert m["mean_episode_seconds"] == pytest.approx(25.0)
    assert m["episodes"] == 4 and m["wall_seconds"] == 1.5
    assert m["terminations"] == {"collision": 1, "success": 2, "timeout": 1}


@pytest.mark.slow
def test_slot_policy_succeeds_without_noise():
    # results/table holds the 5 x 200-episode figure; 40 seeded episodes keep the test short.
    m = evaluate(LaneChangeEnv, SlotPolicy(), episodes=40, seed=1000, progress=False)
    assert m["success_rate"] >= 95.0
    assert m["lane_invasion_rate"] == 0.0
    assert 15.0 < m["mean_episode_seconds"] < 30.0  # the authors' episodes ran 20 to 25 s


def test_a_sweep_label_with_a_comma_stays_one_csv_field():
    import csv
    import io

    from hrl_mujoco.eval.sweep_report import CSV_METRICS, sweep_csv

    point = {"label": "hddqn-pid-lstm (training seed 0, tyre_friction=0.4:1.0)",
             "values": {"tyre_friction": 0.2}, "metrics": {"success_rate": 42.0}}
    rows = list(csv.reader(io.StringIO(sweep_csv([point], ["tyre_friction"]))))
    assert rows[0] == ["policy", "tyre_friction", *CSV_METRICS]
    assert rows[1][:4] == [point["label"], "0.2", "42.0", ""]
