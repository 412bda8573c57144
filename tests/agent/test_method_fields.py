"""A field the user sets by name keeps its value against the method's own settings."""

import pytest

from hrl_mujoco.agent.methods import METHODS
from hrl_mujoco.agent.training import TrainConfig, Trainer, method_fields
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.envs.config import ScenarioConfig


def test_the_method_sets_its_fields_unless_the_user_named_them():
    hddqn, config = METHODS["hddqn"], ScenarioConfig.from_overrides(observe_pose=False)
    assert method_fields(hddqn, config) == {"control": "direct", "observe_pose": True}
    assert method_fields(hddqn, config, {"observe_pose"}) == {"control": "direct"}
    assert method_fields(hddqn, config, {"observation.observe_pose"}) == {"control": "direct"}


def test_another_control_than_the_methods_is_refused():
    config = ScenarioConfig.from_overrides(control="pid")
    with pytest.raises(UserError, match="hddqn runs control=direct"):
        method_fields(METHODS["hddqn"], config, {"control"})
    assert method_fields(METHODS["hddqn-pid"], config, {"control"}) == {}


def test_a_run_trains_in_the_users_field_and_its_checkpoint_keeps_it(tmp_path):
    a = TrainConfig(method="hddqn", out=str(tmp_path / "r"), episodes=2, warmup_episodes=1,
                    quiet=True)
    config = ScenarioConfig.from_overrides(observe_pose=False)
    assert Trainer(a, config).env.config.get("observe_pose") is True
    without = Trainer(a, config, user_fields={"observe_pose"})
    assert without.env.config.get("observe_pose") is False
    assert "observe_pose" not in without.env_overrides  # the default: the checkpoint rebuilds it
