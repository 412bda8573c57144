"""The grid studies' shared cell training (studies/cells.py), at library level."""

import json

from hrl_mujoco.agent.checkpoint import FILENAME
from hrl_mujoco.agent.run_log import read_progress
from hrl_mujoco.agent.training import SUMMARY_NAME
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.studies.cells import POLICY_FILE, train_or_resume, warmup_episodes


def test_warm_start_is_the_papers_or_half_a_short_run():
    assert warmup_episodes(2000) == 100 and warmup_episodes(6) == 3


def test_a_cell_trains_once_keeps_its_weights_and_resumes_a_shorter_run(tmp_path):
    config = ScenarioConfig.from_overrides(goal_distance=60.0)
    policy, training = train_or_resume(tmp_path, "hddqn-pid", seed=0, episodes=4, config=config)
    assert training["episodes"] == 4 and training["resumed_from"] == 0
    assert (tmp_path / POLICY_FILE).exists() and (tmp_path / "run" / FILENAME).exists()
    assert policy.method == "hddqn-pid" and policy.env_overrides["goal_distance"] == 60.0
    # Done: nothing trains again, and the training's record is read back from the run, as a
    # study stopped between the training and its evaluation needs it.
    _, again = train_or_resume(tmp_path, "hddqn-pid", seed=0, episodes=4, config=config)
    assert again == training
    assert json.loads((tmp_path / "run" / SUMMARY_NAME).read_text())["out"] == "."
    # Longer (the same warm start): it resumes from the checkpoint, each episode logged once.
    _, longer = train_or_resume(tmp_path, "hddqn-pid", seed=0, episodes=5, config=config)
    assert longer["resumed_from"] == 4
    assert [row["episode"] for row in read_progress(tmp_path / "run")] == list("01234")
    # Only the kept weights left (a committed cell): they are used as they are.
    (tmp_path / "run" / FILENAME).unlink()
    kept, nothing = train_or_resume(tmp_path, "hddqn-pid", seed=0, episodes=5, config=config)
    assert nothing == {} and kept.meta["episode"] == 5


def test_a_grid_cell_is_named_by_method_coordinates_and_seed_and_kept_once(tmp_path):
    import dataclasses

    from hrl_mujoco.studies.cells import GridCell, kept_or_computed

    @dataclasses.dataclass(frozen=True)
    class Point(GridCell):
        method: str
        road: str
        seed: int

        def labels(self):
            return (self.road,)

    cell = Point("slot-pid", "wet", 3)
    assert cell.name == "slot-pid__wet__seed3"
    assert cell.file(tmp_path) == tmp_path / "cells" / "slot-pid__wet__seed3" / "cell.json"
    calls = []

    def compute(folder, elapsed):
        calls.append(folder)
        return {"value": 1.5, "seconds": elapsed()}

    first = kept_or_computed(cell, tmp_path, "point result", "point", compute)
    assert first["value"] == 1.5 and first["seconds"] >= 0.0
    assert calls == [cell.file(tmp_path).parent]
    assert kept_or_computed(cell, tmp_path, "point result", "point", compute) == first
    assert len(calls) == 1  # kept: not computed again
    cell.file(tmp_path).write_text('{"value": 1.')  # damaged: computed again
    assert kept_or_computed(cell, tmp_path, "point result", "point", compute)["value"] == 1.5
    assert len(calls) == 2
