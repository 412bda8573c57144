"""Evaluation over several worker processes plays the single env's episodes: the same metrics,
the per-episode figures included, for the same seeds."""

import json
import math

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.cli.main import main
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.eval.metrics import EpisodeResult
from hrl_mujoco.studies import evaluation
from hrl_mujoco.studies.evaluation import evaluate


def _without_wall(metrics):
    """The figures without the run's own record (its wall time and provenance: the command
    line differs by the flag)."""
    return {k: v for k, v in metrics.items() if k not in ("wall_seconds", "provenance")}


def test_two_workers_give_the_one_env_metrics_episode_by_episode(monkeypatch):
    seen: dict[int, list[EpisodeResult]] = {1: [], 2: []}
    real = evaluation.aggregate

    def keep(results, wall, n):
        seen[n].extend(results)
        return real(results, wall)

    out = {}
    for n in (1, 2):
        monkeypatch.setattr(evaluation, "aggregate", lambda r, w, n=n: keep(r, w, n))
        out[n] = evaluate(LaneChangeEnv, SlotPolicy(), 5, 11, progress=False, detailed=True,
                          num_envs=n)
    assert out[1]["episodes"] == out[2]["episodes"] == 5
    assert _without_wall(out[1]) == _without_wall(out[2])
    assert len(seen[1]) == len(seen[2]) == 5
    for one, two in zip(seen[1], seen[2]):
        assert (one.total_reward, one.steps, one.termination) == (
            two.total_reward, two.steps, two.termination)
        assert one.extra.keys() == two.extra.keys()
        for key, value in one.extra.items():
            assert value == two.extra[key] or (math.isnan(value) and math.isnan(two.extra[key]))


def test_the_cli_flag_gives_the_same_json(tmp_path):
    files = []
    for n in ("1", "3"):
        files.append(tmp_path / f"m{n}.json")
        assert main(["evaluate", "--episodes", "4", "--seed", "2", "--num-envs", n,
                     "--json", str(files[-1]), "--quiet"]) == 0
    one, three = (json.loads(f.read_text()) for f in files)
    assert one["episodes"] == 4 and _without_wall(one) == _without_wall(three)
