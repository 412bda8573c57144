"""A contact with an obstacle that begins and ends inside one control period is still seen
(NetworkPhysics.obstacle_contact_in_step): the ego can bounce off a car between two of the
env's checks."""

from pathlib import Path

from hrl_mujoco.envs.commonroad.env import CommonRoadEnv

FILE = Path(__file__).resolve().parents[2] / "mjcf_scenes/commonroad/ZAM_Tutorial-1_1_T-1.xml"


def test_a_contact_during_the_substeps_is_kept_after_it_ended(monkeypatch):
    env = CommonRoadEnv(scenario=FILE)
    env.reset(seed=0)
    phys = env.physics
    calls = []

    def touching_once():  # the third physics step touches obstacle 0; none before or after
        calls.append(1)
        return 0 if len(calls) == 3 else None

    monkeypatch.setattr(phys, "ego_obstacle_contact", touching_once)
    phys._ground_contacts = -1  # look after every physics step
    start = phys.step_index
    phys.step(10)
    assert phys.obstacle_contact_in_step() == 0
    ego, step = phys.contact_state()  # the state of the first touch, not the step's end
    assert step == start + 3 and ego.x != phys.ego().x
    phys.step(10)  # a new step call forgets the last one's contact
    assert phys.obstacle_contact_in_step() is None and phys.contact_state() is None


def test_without_contacts_nothing_is_kept():
    env = CommonRoadEnv(scenario=FILE)
    env.reset(seed=0)
    env.physics.step(10)
    assert env.physics.obstacle_contact_in_step() is None
