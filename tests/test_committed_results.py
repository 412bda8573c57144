"""The committed results reproduce: the Table I cells' warm-start episodes (the slot rule, PID
and MPC tracking) run again with the returns their progress.csv holds, to the bit with PID and
to the last digits with the MPC, whose solver's arithmetic follows the CPU.

Bit-equality holds only with the library versions the results were made with (constraints.txt;
with MuJoCo 4.1.0 the figures move after their eighth significant digit, a single episode's
return after its eleventh: 1363.755766234825 becomes 1363.75576622858), so the test runs where those
are installed and says why it skips elsewhere. A change to the code that moves these numbers must
re-run the committed results, or say in its commit which ones no longer reproduce.
"""

from __future__ import annotations

import csv
import json
import re
from importlib.metadata import version
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.envs.config import fields_before, flat_record
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout

ROOT = Path(__file__).resolve().parents[1]
CELLS = ROOT / "results" / "table" / "cells"  # Table I on the default car
EARLIER_CELLS = ROOT / "results" / "table_earlier_car" / "cells"  # before its defaults changed


def pins() -> list[Requirement]:
    """constraints.txt's lines as requirements (comments left out)."""
    lines = (line.split("#", 1)[0].strip()
             for line in (ROOT / "constraints.txt").read_text().splitlines())
    return [Requirement(line) for line in lines if line]


def pinned_versions_differ() -> list[str]:
    """'name installed, pinned' for every pin of constraints.txt that applies here and is not
    what is installed."""
    differ = []
    for req in pins():
        if req.marker is not None and not req.marker.evaluate():
            continue
        installed = version(req.name)
        if not req.specifier.contains(installed, prereleases=True):
            differ.append(f"{req.name} {installed}, pinned {req.specifier}")
    return differ


def test_constraints_pin_only_declared_dependencies_inside_their_ranges():
    declared = {}
    for line in (ROOT / "pyproject.toml").read_text().split("dependencies = [", 1)[1] \
            .split("]", 1)[0].splitlines():
        if line.strip().startswith('"'):
            req = Requirement(line.strip().split('"')[1])
            declared[req.name] = req.specifier
    assert "mujoco" in {pin.name for pin in pins()}
    for pin in pins():
        (exact,) = pin.specifier
        assert exact.operator == "==" and declared[pin.name].contains(exact.version)


@pytest.mark.parametrize("cells", [CELLS, EARLIER_CELLS], ids=["table", "table_earlier_car"])
@pytest.mark.parametrize("cell", ["hddqn-pid-lstm__clean__seed0", "hddqn-mpc-lstm__clean__seed0"])
def test_warm_start_episodes_reproduce_the_committed_returns(cells, cell):
    differ = pinned_versions_differ()
    if differ:
        pytest.skip("the committed results need constraints.txt's versions: " + "; ".join(differ))
    run = cells / cell / "run"
    config = json.loads((run / "config.json").read_text())
    rows = list(csv.DictReader((run / "progress.csv").open()))[:2]
    assert all(row["warm_start"] == "1" for row in rows)
    # The run's scenario: its own fields, and the value of each default changed since.
    env = LaneChangeEnv(**fields_before(config["scenario"]), **config["env_overrides"])
    today, recorded = env.config.to_flat(), flat_record(config["scenario"])
    as_json = json.loads(json.dumps({k: today[k] for k in recorded}))  # tuples become lists
    assert as_json == recorded
    episodes = rollout(env, SlotPolicy(env.config), [int(row["env_seed"]) for row in rows])
    for row, episode in zip(rows, episodes):
        assert (episode.termination, episode.steps) == (row["termination"], int(row["steps"]))
        assert repr(episode.sim_seconds) == row["sim_seconds"]
        if "mpc" in cell:
            # The MPC's QPs are built and solved on numpy and OpenBLAS, whose SIMD paths
            # differ by CPU: on an AVX2 machine the earlier car's return (made on another
            # kind of machine) parts from the committed one in its last digit.
            assert episode.total_reward == pytest.approx(float(row["return"]), rel=1e-12)
        else:
            assert repr(episode.total_reward) == row["return"]  # every digit


def test_a_run_recorded_before_the_defaults_changed_keeps_the_car_it_trained_with():
    from hrl_mujoco.agent.greedy import load_checkpoint_policy
    from hrl_mujoco.agent.policies import load_policy
    from hrl_mujoco.envs.config import RECORDED_BEFORE, ScenarioConfig

    cell = EARLIER_CELLS / "hddqn-pid-lstm__clean__seed0"
    policy = load_checkpoint_policy(cell / "policy.pt")
    assert {k: policy.env_overrides[k] for k in RECORDED_BEFORE} == {
        "tyre_model": "coulomb", "traction_control": False, "stability_control": False,
        "loss_of_control_sideslip": 0.0}
    _, _, run = load_policy(str(cell / "policy.pt"))
    assert run.vehicle_params.tyre_model == "coulomb" and not run.vehicle_params.traction_control
    # Asked for today's car, it runs in it.
    asked = ScenarioConfig.from_overrides(tyre_model="peak")
    assert load_policy(str(cell / "policy.pt"), asked)[2].vehicle_params.tyre_model == "peak"
    assert ScenarioConfig().vehicle_params.tyre_model == "peak"


# An absolute path under the roots a machine's folders sit in.
MACHINE_PATH = re.compile(r"/(?:work|tmp|home)/[^\s\"'`,)]+")


def test_no_committed_result_records_a_path_of_the_machine_that_made_it():
    absolute = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "results").rglob("*"))
                if p.suffix in (".json", ".md", ".csv") and p.is_file()
                and MACHINE_PATH.search(p.read_text())]
    # The writers record paths inside a study's folder or the working directory relatively:
    # a study run from the repository root with its --out inside it records none.
    assert absolute == []
