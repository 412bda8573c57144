"""Gymnasium users: rendering modes, videos in simulated time, per-episode conditions, outside
policies (a function, an object with predict, an SB3 model), experiment tracking."""

import json
import sys
import textwrap

import gymnasium as gym
import pytest

import hrl_mujoco  # noqa: F401  (registers the ids)
from hrl_mujoco.cli.main import main
from hrl_mujoco.envs.rendering import RenderError


def test_render_modes_and_frame_rate(backend):
    env = gym.make("hrl_mujoco/LaneChange-v0", render_mode="rgb_array_list", camera="top",
                   width=96, height=64)
    assert env.metadata["render_fps"] == 20.0  # 1 / control period
    env.reset(seed=0)
    _, _, _, _, info = env.step((0, 2))  # wait: 0.65 s, 13 control periods
    frames = env.render()
    assert len(frames) == 1 + round(info["step_duration"] / 0.05)  # the reset frame + periods
    assert frames[0].shape == (64, 96, 3) and env.render() == []  # drained
    single = gym.make("hrl_mujoco/LaneChange-v0", render_mode="rgb_array", width=80, height=60)
    single.reset(seed=0)
    assert single.render().shape == (60, 80, 3)
    quiet = gym.make("hrl_mujoco/LaneChange-v0")
    quiet.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert quiet.render() is None
    with pytest.raises(ValueError, match="camera 'side'"):
        gym.make("hrl_mujoco/LaneChange-v0", camera="side")


def test_human_mode_needs_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("hrl_mujoco/LaneChange-v0", render_mode="human")
    if sys.platform.startswith("linux"):
        with pytest.raises(RenderError, match="needs a display"):
            env.reset(seed=0)


@pytest.mark.slow
def test_record_video_plays_in_simulated_time(tmp_path, backend):
    pytest.importorskip("moviepy")
    import imageio_ffmpeg

    from hrl_mujoco.envs.wrappers import RecordVideo

    env = gym.make("hrl_mujoco/LaneChange-v0", render_mode="rgb_array_list", width=96,
                   height=64, time_limit=4.0)
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda k: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step((0, 1))
        done = terminated or truncated
    recorded = len(env.recorded_frames)
    env.close()
    # The reset frame and one per control period: the video lasts the simulated time.
    assert recorded == 1 + round(info["sim_time"] / 0.05) == 81
    (video,) = tmp_path.glob("*.mp4")
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    frames = sum(1 for _ in reader)
    assert meta["fps"] == pytest.approx(20.0)
    assert recorded - 1 <= frames <= recorded  # moviepy may drop the last frame
    assert meta["duration"] == pytest.approx(info["sim_time"], abs=0.06)


def test_gymnasiums_own_record_video_over_rgb_array_gets_every_control_period(tmp_path,
                                                                              backend):
    pytest.importorskip("moviepy")
    import imageio_ffmpeg

    env = gym.make("hrl_mujoco/LaneChange-v0", render_mode="rgb_array", width=96, height=64,
                   time_limit=4.0)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"),
                                   episode_trigger=lambda k: True, disable_logger=True)
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step((0, 1))
        steps, done = steps + 1, terminated or truncated
    recorded = len(env.recorded_frames)
    env.close()
    # The reset frame and one per control period (80 in 4 s), not one per step.
    assert steps < 10 and recorded == 1 + round(info["sim_time"] / 0.05) == 81
    (video,) = (tmp_path / "videos").glob("*.mp4")
    meta = next(imageio_ffmpeg.read_frames(str(video)))
    assert meta["fps"] == pytest.approx(20.0)
    assert meta["duration"] == pytest.approx(info["sim_time"], abs=0.06)


def test_the_env_checker_is_on_and_check_env_passes_as_documented():
    from gymnasium.utils.env_checker import check_env
    from gymnasium.wrappers.common import PassiveEnvChecker

    env = gym.make("hrl_mujoco/LaneChange-v0")
    assert isinstance(env.env, PassiveEnvChecker)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning from the checker's own tests
        for env_id in ("hrl_mujoco/LaneChange-v0", "hrl_mujoco/LaneChangeFlat-v0"):
            check_env(gym.make(env_id).unwrapped, skip_render_check=True)
    off = gym.make("hrl_mujoco/LaneChange-v0", disable_env_checker=True)
    assert not isinstance(off.env, PassiveEnvChecker)


def test_reset_options_set_conditions_for_one_episode():
    env = gym.make("hrl_mujoco/LaneChange-v0")
    env.reset(seed=0, options={"tyre_friction": 0.3, "noise_std": 0.1})
    physics = env.unwrapped.physics
    assert env.unwrapped.config.observation.noise_std == 0.1 and physics.model.pair_friction[0, 0] == 0.3
    env.reset(seed=0)
    assert env.unwrapped.config.observation.noise_std == 0.0 and physics.model.pair_friction[0, 0] == 1.0
    with pytest.raises(ValueError, match="'lane_width' is not a condition field"):
        env.reset(seed=0, options={"lane_width": 3.0})
    with pytest.raises(ValueError, match="tyre_friction"):
        env.reset(seed=0, options={"tyre_friction": 9.0})


@pytest.fixture()
def policy_module(tmp_path, monkeypatch):
    (tmp_path / "my_policies.py").write_text(textwrap.dedent("""
        def always_wait(obs):
            return (0, 2)

        class Flat:
            def predict(self, obs):
                return 1, None  # (action, state) like SB3: follow, short

        flat = Flat()
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    return "my_policies"


def test_outside_policies_are_evaluated(policy_module, capsys):
    assert main(["evaluate", "--policy", f"{policy_module}:always_wait", "--episodes", "2",
                 "--quiet", "--json"]) == 0
    waiting = json.loads(capsys.readouterr().out)
    assert waiting["terminations"] == {"timeout": 2} and waiting["policy"].endswith("always_wait")
    assert main(["evaluate", "--policy", f"{policy_module}:flat", "--episodes", "2",
                 "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mean_decisions"] > 1
    assert main(["evaluate", "--policy", f"{policy_module}:nothing", "--episodes", "1"]) == 2
    assert "has no callable or predict() object 'nothing'" in capsys.readouterr().err


def test_an_sb3_model_is_loaded_without_running_code_from_it(tmp_path, monkeypatch, capsys):
    sb3 = pytest.importorskip("stable_baselines3")
    import cloudpickle

    env = gym.make("hrl_mujoco/LaneChangeFlat-v0")
    model = sb3.DQN("MlpPolicy", env, learning_starts=5, seed=0, verbose=0)
    model.learn(20)
    path = tmp_path / "dqn.zip"
    model.save(path)

    def refuse(*args, **kwargs):
        raise AssertionError("code from the model file would run")

    monkeypatch.setattr(cloudpickle, "loads", refuse)
    assert main(["evaluate", "--policy", f"sb3:{path}", "--episodes", "2", "--quiet",
                 "--json"]) == 0
    metrics = json.loads(capsys.readouterr().out)
    assert metrics["episodes"] == 2 and metrics["policy"] == f"sb3:{path}"
    (tmp_path / "bad.zip").write_text("not a zip")
    assert main(["evaluate", "--policy", f"sb3:{tmp_path / 'bad.zip'}", "--episodes", "1"]) == 2
    assert "is not a Stable-Baselines3 model" in capsys.readouterr().err


def test_set_and_scenario_files_reach_the_run_config(tmp_path, capsys):
    scenario = tmp_path / "long.toml"
    scenario.write_text('goal_distance = 100.0\nreward_time = -2.0\n')
    out = tmp_path / "run"
    assert main(["train", "--scenario", str(scenario), "--set", "traffic_speed_max=5.5",
                 "--episodes", "2", "--warmup-episodes", "1", "--lstm-size", "8",
                 "--hidden", "8", "--out", str(out), "--quiet"]) == 0
    config = json.loads((out / "config.json").read_text())["scenario"]
    assert (config["task"]["goal_distance"], config["rewards"]["time"],
            config["traffic"]["speed_max"]) == (100.0, -2.0, 5.5)
    assert json.loads((out / "config.json").read_text())["args"]["out"] == "."  # no machine path
    assert capsys.readouterr().err.strip().endswith(
        f"score the agent without exploration: hrl-mujoco evaluate --checkpoint {out}")
    for argv, fragment in [(["--set", "grip=1"], "unknown scenario field 'grip'"),
                           (["--set", "goal_distance=far"], "goal_distance=far: not a valid"),
                           (["--set", "goal_distance=5000"], "'goal_distance'"),
                           (["--scenario", "rainy"], "unknown scenario 'rainy'")]:
        assert main(["evaluate", *argv, "--episodes", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and fragment in err[0]


@pytest.mark.slow
def test_training_is_tracked_offline(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    out = tmp_path / "run"
    assert main(["train", "--track", "--episodes", "2", "--warmup-episodes", "1",
                 "--lstm-size", "8", "--hidden", "8", "--out", str(out), "--quiet"]) == 0
    runs = list((out / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and list(runs[0].glob("*.wandb"))


def test_a_damaged_training_log_stops_a_resume_with_its_name(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--episodes", "4", "--warmup-episodes", "1", "--lstm-size", "8",
            "--hidden", "8", "--checkpoint-every", "2", "--out", str(out), "--quiet"]
    assert main([*args[:2], "2", *args[3:]]) == 0  # two episodes, a checkpoint
    log = out / "progress.csv"
    log.write_text(log.read_text()[:-40])  # the last row cut short
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert main([*args, "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{log}: damaged training log" in err and "restore the file" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_sb3s_vec_video_recorder_keeps_one_frame_per_decision(tmp_path, backend):
    """What docs/environment.md says of SB3's recorder: it renders once per VecEnv step (one
    decision), so a 4 s episode gives a frame per decision, not the 81 of the control periods."""
    pytest.importorskip("moviepy")
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    import numpy as np

    venv = vec_env.DummyVecEnv([lambda: gym.make(
        "hrl_mujoco/LaneChange-v0", render_mode="rgb_array", width=96, height=64,
        time_limit=4.0)])
    recorder = vec_env.VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda k: k == 0,
                                        video_length=10_000)
    recorder.reset()
    steps, done = 0, False
    while not done:
        _, _, dones, infos = recorder.step(np.array([[0, 1]]))
        steps, done = steps + 1, bool(dones[0])
    recorded = len(recorder.recorded_frames)
    recorder.close()
    assert infos[0]["sim_time"] == pytest.approx(4.0)
    assert steps == 1 and recorded == 1 + steps == 2


def test_the_readmes_random_agent_prints_what_the_readme_says(capsys):
    """README's quick start, run as written: its comment is the line it prints."""
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    block = readme.split("A random agent through Gymnasium:\n\n", 1)[1].split("\n\n", 1)[0]
    code = textwrap.dedent(block)
    expected = re.search(r"#\s*(.+)$", code.splitlines()[-1]).group(1).strip()
    exec(compile(code, "README.md", "exec"), {})  # noqa: S102 (the README's own snippet)
    assert capsys.readouterr().out.strip() == expected
