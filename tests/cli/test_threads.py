"""The verbs that run a network use one torch thread, as training does."""

import torch

from hrl_mujoco.cli.main import NETWORK_VERBS, main


def test_evaluate_runs_torch_on_one_thread(tmp_path):
    assert NETWORK_VERBS == {"evaluate", "render", "sweep", "table", "transfer", "pipeline",
                             "scenario-study", "benchmark"}
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        assert main(["evaluate", "--episodes", "1", "--quiet",
                     "--json", str(tmp_path / "m.json")]) == 0
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
