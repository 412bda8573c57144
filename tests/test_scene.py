"""The MJCF scene: composition, naming, and stability under random in-range commands."""

import mujoco
import numpy as np
import pytest

from hrl_mujoco.mjcf_scenes import SceneSpec, TrafficCarSpec, build_model

NAMED = {
    "body": (mujoco.mjtObj.mjOBJ_BODY, "nbody"),
    "joint": (mujoco.mjtObj.mjOBJ_JOINT, "njnt"),
    "geom": (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
    "actuator": (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu"),
    "camera": (mujoco.mjtObj.mjOBJ_CAMERA, "ncam"),
}


@pytest.fixture(scope="module")
def model():
    return build_model()


@pytest.mark.parametrize("kind", NAMED)
def test_every_element_is_named(model, kind):
    obj, count = NAMED[kind]
    start = 1 if kind == "body" else 0  # body 0 is the world
    names = [mujoco.mj_id2name(model, obj, i) for i in range(start, getattr(model, count))]
    assert all(names), f"unnamed {kind}"
    assert len(set(names)) == len(names)


def test_cameras_and_actuators(model):
    for camera in ("ego/chase", "ego/top", "ego/driver", "overview"):
        assert model.camera(camera).id >= 0
    limits = {model.actuator(i).name: tuple(model.actuator_ctrlrange[i]) for i in range(model.nu)}
    assert limits["ego/steer"] == (-0.6, 0.6)  # rad (compiler angle="radian")
    assert limits["ego/throttle"] == (0.0, 1.0) and limits["ego/brake"] == (0.0, 1.0)


def test_ego_mass_and_wheels(model):
    assert model.body_subtreemass[model.body("ego/").id] == pytest.approx(1520.0)
    for wheel in ("front_left", "front_right", "rear_left", "rear_right"):
        assert model.joint(f"ego/{wheel}_spin").type == mujoco.mjtJoint.mjJNT_HINGE


def test_traffic_count_is_configurable():
    spec = SceneSpec(traffic=(TrafficCarSpec("obstacle", 0, parked=True),
                              TrafficCarSpec("car_a", 1), TrafficCarSpec("car_b", 1),
                              TrafficCarSpec("car_c", 1)))
    model = build_model(spec)
    assert model.actuator("car_c/speed").id >= 0


def test_ten_seconds_of_random_commands_raise_no_warning(model):
    data = mujoco.MjData(model)
    data.joint("obstacle/drive").qpos = 60.0
    data.joint("car_b/drive").qpos = 12.0
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for _ in range(int(10.0 / 0.05)):  # new random command every 50 ms
        data.ctrl[:] = rng.uniform(lo, hi)
        data.ctrl[model.actuator("car_a/speed").id] = rng.uniform(0, 6)
        data.ctrl[model.actuator("car_b/speed").id] = rng.uniform(0, 6)
        mujoco.mj_step(model, data, nstep=10)
    assert data.time == pytest.approx(10.0)
    assert sum(w.number for w in data.warning) == 0
    assert np.isfinite(data.qpos).all()
