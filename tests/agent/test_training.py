"""Training runs: reproducibility, checkpoint/resume, Ctrl-C, evaluation and bad input."""

import argparse
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import pytest
import torch

from hrl_mujoco.agent.checkpoint import FILENAME
from hrl_mujoco.agent.greedy import load_checkpoint_policy
from hrl_mujoco.agent.run_log import CSV_NAME
from hrl_mujoco.agent.training import TrainConfig, episode_seed, train
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.cli.arguments import TrainArgs, add_dataclass_args
from hrl_mujoco.envs.config import NOISE_STD
from hrl_mujoco.envs.lane_change import OBS_SIZE, LaneChangeEnv
from hrl_mujoco.studies.evaluation import evaluate


@pytest.fixture(autouse=True)
def sigint_as_a_terminal_sends_it():
    """SIGINT raises KeyboardInterrupt in these tests even where the test process was started
    with it ignored (a job started with & by a script inherits SIG_IGN, which training keeps);
    the training subprocesses they start get it too (a caught signal is reset on exec)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


pytestmark = pytest.mark.slow  # trainings and subprocesses: the full run only

KEYS = {"success_rate", "collision_rate", "lane_invasion_rate", "total_average_reward",
        "episodes", "mean_episode_seconds", "wall_seconds"}
# Small and quick: a handful of warm-start episodes, tiny networks, several updates per step so
# that the weights really move in a short run.
SMALL = {"episodes": 16, "warmup_episodes": 4, "lstm_size": 8, "hidden": "8", "batch_size": 16,
         "buffer_size": 200, "updates_per_step": 2.0, "target_update_every": 5,
         "epsilon_decay": 0.9, "checkpoint_every": 5, "quiet": True}


def small(out: Path, **kw) -> TrainConfig:
    return TrainConfig(out=str(out), **{**SMALL, **kw})


def weights(run: Path) -> dict[str, torch.Tensor]:
    ckpt = torch.load(run / FILENAME, weights_only=True)
    return {f"{lv}.{kind}.{k}": v for lv, level in ckpt["agent"]["levels"].items()
            for kind in ("online", "target") for k, v in level[kind].items()}


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """One short run shared by the read-only tests below."""
    out = tmp_path_factory.mktemp("run") / "r"
    train(small(out))
    return out


def test_same_seed_gives_the_same_curve_number_by_number(trained, tmp_path):
    train(small(tmp_path / "again"))
    assert (tmp_path / "again" / CSV_NAME).read_text() == (trained / CSV_NAME).read_text()
    a, b = weights(trained), weights(tmp_path / "again")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    rows = (trained / CSV_NAME).read_text().splitlines()
    assert len(rows) == 1 + SMALL["episodes"]
    # ... and the run really learned something: updates happened and losses were logged.
    last = dict(zip(rows[0].split(","), rows[-1].split(",")))
    assert int(last["updates"]) > 20 and float(last["option_td_loss"]) > 0.0
    train(small(tmp_path / "other", seed=1))
    assert (tmp_path / "other" / CSV_NAME).read_text() != (trained / CSV_NAME).read_text()


def test_resume_equals_an_uninterrupted_run(trained, tmp_path):
    out = tmp_path / "r"
    train(small(out, episodes=7))  # stops at 7: not a multiple of checkpoint_every
    assert torch.load(out / FILENAME, weights_only=True)["episode"] == 7
    summary = train(small(out, resume=True))
    assert summary["resumed_from"] == 7
    assert (out / CSV_NAME).read_text() == (trained / CSV_NAME).read_text()
    a, b = weights(trained), weights(out)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_run_records_its_library_versions_and_a_resume_on_others_says_so(tmp_path, capsys):
    out = tmp_path / "r"
    train(small(out, episodes=5))
    config = json.loads((out / "config.json").read_text())
    assert config["versions"]["mujoco"] == mujoco.__version__
    assert config["versions"]["torch"] == torch.__version__
    train(small(out, episodes=6, resume=True))
    assert "warning" not in capsys.readouterr().err  # same versions: nothing to say
    config["versions"]["mujoco"] = "3.0.0"
    (out / "config.json").write_text(json.dumps(config))
    train(small(out, episodes=7, resume=True))
    err = capsys.readouterr().err
    assert f"mujoco 3.0.0 (now {mujoco.__version__})" in err and "to the bit" in err


def test_keyboard_interrupt_mid_episode_saves_the_last_episode_and_resumes_exactly(
        trained, tmp_path, monkeypatch):
    out = tmp_path / "r"
    real_step, calls = LaneChangeEnv.step, {"n": 0}

    def step(self, action):
        calls["n"] += 1
        if calls["n"] == 40:  # somewhere inside a learning episode
            raise KeyboardInterrupt
        return real_step(self, action)

    monkeypatch.setattr(LaneChangeEnv, "step", step)
    with pytest.raises(KeyboardInterrupt):
        train(small(out))
    monkeypatch.setattr(LaneChangeEnv, "step", real_step)
    done = torch.load(out / FILENAME, weights_only=True)["episode"]
    rows = (out / CSV_NAME).read_text().splitlines()
    assert 0 < done < SMALL["episodes"] and len(rows) == 1 + done
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    train(small(out, resume=True))
    assert (out / CSV_NAME).read_text() == (trained / CSV_NAME).read_text()
    a, b = weights(trained), weights(out)
    assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_on_the_command_process_saves_a_checkpoint(tmp_path, signum, code):
    """A real SIGINT or SIGTERM to a training process: it exits 128 + the signal's number
    with a checkpoint at a whole episode."""
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-m", "hrl_mujoco.cli", "train", "--out", str(out),
                             "--episodes", "100000", "--warmup-episodes", "2", "--lstm-size",
                             "8", "--hidden", "8", "--checkpoint-every", "100000", "--quiet"],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:  # wait for a few episodes in the log
        csv = out / CSV_NAME
        if csv.exists() and len(csv.read_text().splitlines()) > 6:
            break
        time.sleep(0.2)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=300)  # a guard against a hang, not a timing
    assert proc.returncode == code, err
    ckpt = torch.load(out / FILENAME, weights_only=True)
    assert ckpt["episode"] >= 6 and "continue with --resume" in err and "Traceback" not in err
    assert len((out / CSV_NAME).read_text().splitlines()) >= 1 + ckpt["episode"]


# --- a stop signal in any phase: the saved run resumes to the uninterrupted numbers ----------
# hddqn with a short DQfD pre-training: 3 warm-start episodes, 10 updates on them, 2 learning.
DEMO = {"method": "hddqn", "episodes": 5, "warmup_episodes": 3, "pretrain_updates": 10,
        "demo_batch": 4}


@pytest.fixture(scope="module")
def trained_demo(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "r"
    train(small(out, **DEMO))
    return out


def signal_at(monkeypatch, owner, name: str, signum: int, *calls: int) -> None:
    """``owner.name`` raises ``signum`` in this process at the start of its given calls (1 =
    the first), then does its work: the signal lands inside that phase, at a known place."""
    real, count = getattr(owner, name), [0]

    def wrapped(*args, **kw):
        count[0] += 1
        if count[0] in calls:
            signal.raise_signal(signum)
        return real(*args, **kw)

    monkeypatch.setattr(owner, name, wrapped)


def interrupt_and_resume(args: TrainConfig, reference: Path, monkeypatch) -> dict:
    """Run ``args`` until the planted signal stops it, resume it without the hooks and compare
    with the uninterrupted ``reference`` run, byte for byte and weight by weight. Returns what
    the interrupted run left: the exception, its checkpoint and its progress.csv rows."""
    out = Path(args.out)
    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt) as stop:
        train(args)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers
    left = {"stop": stop.value, "ckpt": torch.load(out / FILENAME, weights_only=True),
            "rows": (out / CSV_NAME).read_text().splitlines(),
            "stray": [p.name for p in out.iterdir() if ".partial" in p.name]}
    monkeypatch.undo()
    summary = train(dataclasses.replace(args, resume=True))
    assert (out / CSV_NAME).read_bytes() == (reference / CSV_NAME).read_bytes()
    a, b = weights(reference), weights(out)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert summary["resumed_from"] == left["ckpt"]["episode"] == len(left["rows"]) - 1
    assert not left["stray"]
    return left


def test_sigint_in_the_learning_updates_saves_the_finished_episode(trained, tmp_path,
                                                                    monkeypatch):
    """The signal is held until the episode is stored, trained on and logged, then saved as
    done: the third learning episode (episode 6) is the checkpoint's last."""
    from hrl_mujoco.agent.training import Trainer

    signal_at(monkeypatch, Trainer, "_learn", signal.SIGINT, 3)
    left = interrupt_and_resume(small(tmp_path / "r"), trained, monkeypatch)
    assert left["ckpt"]["episode"] == 7 and left["stop"].signum == signal.SIGINT


def test_sigint_in_a_checkpoint_write(trained, tmp_path, monkeypatch):
    """Inside the periodic write after episode 4: it completes, the checkpoint holds 5."""
    from hrl_mujoco.agent import checkpoint

    signal_at(monkeypatch, checkpoint, "save_checkpoint", signal.SIGINT, 1)
    left = interrupt_and_resume(small(tmp_path / "r"), trained, monkeypatch)
    assert left["ckpt"]["episode"] == 5 and left["stop"].signum == signal.SIGINT


def test_sigterm_in_an_env_step_saves_the_episodes_before_it(trained, tmp_path, monkeypatch):
    """SIGTERM stops the rollout at once (the unfinished episode's draws are undone); a Ctrl-C
    inside the save that follows waits for it (else the periodic checkpoint at 5 would stay)."""
    from hrl_mujoco.agent import checkpoint

    signal_at(monkeypatch, LaneChangeEnv, "step", signal.SIGTERM, 49)
    signal_at(monkeypatch, checkpoint, "save_checkpoint", signal.SIGINT, 2)
    steps = [int(r.split(",")[10]) for r in (trained / CSV_NAME).read_text().splitlines()[1:]]
    in_episode = next(e for e in range(len(steps)) if sum(steps[:e + 1]) >= 49)
    assert in_episode > SMALL["checkpoint_every"]
    left = interrupt_and_resume(small(tmp_path / "r"), trained, monkeypatch)
    assert left["ckpt"]["episode"] == in_episode and left["stop"].signum == signal.SIGTERM


def test_sigint_inside_the_pre_training_continues_it(trained_demo, tmp_path, monkeypatch):
    """Stopped after 4 of the 10 pre-training updates: the checkpoint says so, the resumed run
    does the other 6 and nothing twice."""
    from hrl_mujoco.agent.dqn import HierarchicalDDQN

    signal_at(monkeypatch, HierarchicalDDQN, "update", signal.SIGINT, 4)
    left = interrupt_and_resume(small(tmp_path / "r", **DEMO), trained_demo, monkeypatch)
    assert left["ckpt"]["episode"] == DEMO["warmup_episodes"]
    assert left["ckpt"]["progress"]["pretrain_updates_done"] == 4


def test_sigterm_after_the_pre_training_does_not_repeat_it(trained_demo, tmp_path,
                                                           monkeypatch):
    """SIGTERM in the first env step after the pre-training (episode 3's rollout)."""
    from hrl_mujoco.agent.training import Trainer

    real_pretrain, real_step, armed = Trainer._pretrain, LaneChangeEnv.step, [False]

    def pretrain(self):
        real_pretrain(self)
        armed[0] = True

    def step(self, action):
        if armed[0]:
            armed[0] = False
            signal.raise_signal(signal.SIGTERM)
        return real_step(self, action)

    monkeypatch.setattr(Trainer, "_pretrain", pretrain)
    monkeypatch.setattr(LaneChangeEnv, "step", step)
    left = interrupt_and_resume(small(tmp_path / "r", **DEMO), trained_demo, monkeypatch)
    assert left["ckpt"]["episode"] == DEMO["warmup_episodes"]
    assert left["ckpt"]["progress"]["pretrain_updates_done"] == DEMO["pretrain_updates"]
    assert left["stop"].signum == signal.SIGTERM


def test_a_checkpoint_without_the_pre_training_count_resumes_as_before(trained_demo,
                                                                       tmp_path):
    """Checkpoints written before ``pretrain_updates_done`` existed: one at the warm start's
    end pre-trains on resume, as then."""
    out = tmp_path / "r"
    train(small(out, **{**DEMO, "episodes": DEMO["warmup_episodes"]}))
    ckpt = torch.load(out / FILENAME, weights_only=True)
    ckpt["progress"].pop("pretrain_updates_done", None)
    torch.save(ckpt, out / FILENAME)
    train(small(out, **DEMO, resume=True))
    assert (out / CSV_NAME).read_bytes() == (trained_demo / CSV_NAME).read_bytes()
    a, b = weights(trained_demo), weights(out)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_checkpoint_is_plain_data_with_run_metadata(trained):
    ckpt = torch.load(trained / FILENAME, weights_only=True)  # no code runs on load
    assert ckpt["method"] == "hddqn-pid-lstm" and ckpt["obs_size"] == 14
    assert ckpt["noise_std"] == 0.0 and ckpt["episode"] == SMALL["episodes"]
    config = json.loads((trained / "config.json").read_text())
    assert config["args"]["seed"] == 0 and config["scenario"]["observation"]["noise_std"] == 0.0
    assert config["scenario"]["task"]["goal_distance"] == 90.0  # the config's sections
    try:  # TensorBoard scalars only when tensorboard is installed
        import tensorboard  # noqa: F401
    except ImportError:
        return
    events = list((trained / "tb").glob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0


def test_evaluate_a_checkpoint_writes_the_metric_keys(trained):
    policy = load_checkpoint_policy(trained)
    assert policy.method == "hddqn-pid-lstm" and policy.env_overrides["noise_std"] == 0.0
    metrics = evaluate(lambda: LaneChangeEnv(**policy.env_overrides), policy, 3, 5,
                       progress=False)
    assert KEYS <= set(metrics) and metrics["episodes"] == 3
    again = evaluate(lambda: LaneChangeEnv(**policy.env_overrides), policy, 3, 5,
                     progress=False)
    assert again["total_average_reward"] == metrics["total_average_reward"]  # greedy, reset


def test_policy_history_is_three_steps_and_reset_clears_it(trained):
    policy = load_checkpoint_policy(trained / FILENAME)
    env = LaneChangeEnv()
    obs, _ = env.reset(seed=3)
    policy.reset()
    policy(obs)
    assert policy.history.steps.shape == (3, 14)
    assert all((row == obs).all() for row in policy.history.steps)  # padded with the first
    policy(obs + 1)
    assert (policy.history.steps[-1] == obs + 1).all() and (policy.history.steps[0] == obs).all()
    policy.reset()
    assert policy.history.steps is None


def test_the_other_methods_train_and_evaluate(tmp_path):
    for method, control in (("hddqn-pid", "pid"), ("ddqn-pid", "pid"), ("hddqn", "direct")):
        out = tmp_path / method
        train(small(out, method=method, episodes=4, warmup_episodes=2))
        policy = load_checkpoint_policy(out, method=method)
        assert policy.env_overrides.get("control", "pid") == control
        overrides = policy.env_overrides
        metrics = evaluate(lambda o=overrides: LaneChangeEnv(**o), policy, 2, 0, progress=False)
        assert metrics["episodes"] == 2


def test_direct_control_keeps_its_warm_start_episodes_and_resumes_exactly(tmp_path):
    """hddqn learns from its warm start as DQfD does: the rule's episodes stay in their own
    replay after the learner's have pushed them out of the main one, the margin losses are
    logged, and a resumed run equals an uninterrupted one number by number."""
    from hrl_mujoco.agent.training import Trainer

    kw = {"method": "hddqn", "episodes": 8, "warmup_episodes": 3, "pretrain_updates": 10,
          "buffer_size": 200, "demo_batch": 4}
    full = Trainer(small(tmp_path / "full", **kw))
    full.run()
    assert full.dqn.demo_margin == 0.8 and full.demos.num_episodes == 3
    warm_steps = sum(n for _, n in full.demos.episodes)
    assert full.buffer.num_episodes < 8  # the main replay has dropped early episodes
    rows = (tmp_path / "full" / CSV_NAME).read_text().splitlines()
    last = dict(zip(rows[0].split(","), rows[-1].split(",")))
    assert float(last["option_margin_loss"]) > 0.0 and float(last["planner_margin_loss"]) > 0.0
    # 10 pre-training updates, then updates_per_step = 2 per collected learning step.
    learning_steps = sum(int(r.split(",")[10]) for r in rows[1 + 3:])
    assert int(last["updates"]) == 10 + 2 * learning_steps and warm_steps > 0
    train(small(tmp_path / "part", **{**kw, "episodes": 5}))
    train(small(tmp_path / "part", **kw, resume=True))
    assert ((tmp_path / "part" / CSV_NAME).read_text()
            == (tmp_path / "full" / CSV_NAME).read_text())
    a, b = weights(tmp_path / "full"), weights(tmp_path / "part")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_waypoint_methods_keep_plain_double_dqn(trained):
    ckpt = torch.load(trained / FILENAME, weights_only=True)
    assert ckpt["demo_replay"] is None and "option_margin_loss" not in (
        trained / CSV_NAME).read_text().splitlines()[0]


def test_noise_run_records_its_noise_level(tmp_path):
    train(small(tmp_path / "n", episodes=3), noise_std=NOISE_STD)
    policy = load_checkpoint_policy(tmp_path / "n")
    assert policy.noise_std == NOISE_STD and policy.env_overrides["noise_std"] == NOISE_STD


# --- bad input: one UserError, nothing in the folder touched --------------------------------
def test_missing_truncated_and_corrupted_checkpoints(trained, tmp_path):
    with pytest.raises(UserError, match="not found"):
        load_checkpoint_policy(tmp_path / "nowhere")
    with pytest.raises(UserError, match="holds no checkpoint.pt"):
        load_checkpoint_policy(tmp_path)
    data = (trained / FILENAME).read_bytes()
    (tmp_path / "half.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(UserError, match="truncated or corrupted"):
        load_checkpoint_policy(tmp_path / "half.pt")
    (tmp_path / "junk.pt").write_bytes(os.urandom(4096))
    with pytest.raises(UserError, match="truncated or corrupted"):
        load_checkpoint_policy(tmp_path / "junk.pt")
    torch.save({"hello": 1}, tmp_path / "foreign.pt")
    with pytest.raises(UserError, match="not an hrl-mujoco checkpoint"):
        load_checkpoint_policy(tmp_path / "foreign.pt")


def test_checkpoint_of_another_method_or_observation_size(trained, tmp_path):
    with pytest.raises(UserError, match="trained with method hddqn-pid-lstm, not hddqn-pid"):
        load_checkpoint_policy(trained, method="hddqn-pid")
    ckpt = torch.load(trained / FILENAME, weights_only=True)
    torch.save({**ckpt, "obs_size": 12}, tmp_path / "obs12.pt")
    with pytest.raises(UserError, match="observations of size 12"):
        load_checkpoint_policy(tmp_path / "obs12.pt", obs_size=OBS_SIZE)
    # A method label that does not match the weights inside (here: flat label, hierarchical
    # weights) is caught when the networks are built.
    torch.save({**ckpt, "method": "ddqn-pid", "network": {**ckpt["network"],
                                                         "hierarchical": False}},
               tmp_path / "mixed.pt")
    with pytest.raises(UserError, match="does not match"):
        load_checkpoint_policy(tmp_path / "mixed.pt")


def test_resume_refuses_another_method_or_settings_and_touches_nothing(trained):
    before = snapshot(trained)
    with pytest.raises(UserError, match="trained with method hddqn-pid-lstm, not hddqn-pid"):
        train(small(trained, method="hddqn-pid", resume=True, episodes=20))
    with pytest.raises(UserError, match="--learning-rate"):
        train(small(trained, learning_rate=1e-3, resume=True, episodes=20))
    with pytest.raises(UserError, match="already holds a run"):
        train(small(trained))
    assert snapshot(trained) == before


def test_a_setting_the_checkpoint_lacks_is_compared_at_its_default(trained, tmp_path):
    """A checkpoint from before a setting existed ran at the setting's default: resuming it
    with the default continues, with another value is refused."""
    import shutil

    out = tmp_path / "r"
    shutil.copytree(trained, out)
    ckpt = torch.load(out / FILENAME, weights_only=True)
    del ckpt["args"]["demo_batch"]
    torch.save(ckpt, out / FILENAME)
    default = TrainConfig().demo_batch
    with pytest.raises(UserError, match=f"--demo-batch {default!r} \\(got {default + 1}\\)"):
        train(small(out, resume=True, episodes=SMALL["episodes"] + 1, demo_batch=default + 1))
    train(small(out, resume=True, episodes=SMALL["episodes"] + 1))


def test_resume_from_a_truncated_checkpoint_touches_nothing(trained, tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    data = (trained / FILENAME).read_bytes()
    (out / FILENAME).write_bytes(data[:1000])
    (out / CSV_NAME).write_text("keep\n")
    before = snapshot(out)
    with pytest.raises(UserError, match="truncated or corrupted"):
        train(small(out, resume=True))
    with pytest.raises(UserError, match="not found"):
        train(small(tmp_path / "absent", resume=True))
    assert snapshot(out) == before and not (tmp_path / "absent").exists()


@pytest.mark.parametrize("field, value, fragment", [
    ("learning_rate", -1e-3, "--learning-rate must be > 0"),
    ("batch_size", 0, "--batch-size must be > 0"),
    ("gamma", 1.5, "--gamma must be in [0, 1]"),
    ("epsilon_decay", 0.0, "--epsilon-decay must be in (0, 1]"),
    ("episodes", 0, "--episodes must be > 0"),
    ("hidden", "64,x", "--hidden must be"),
    ("buffer_size", -5, "--buffer-size must be > 0"),
    ("demo_margin", -0.1, "--demo-margin must be >= 0"),
    ("pretrain_updates", -1, "--pretrain-updates must be >= 0"),
])
def test_invalid_hyperparameters_are_refused_up_front(tmp_path, field, value, fragment):
    out = tmp_path / "r"
    with pytest.raises(UserError, match=fragment.replace("[", r"\[").replace("(", r"\(")):
        train(small(out, **{field: value}))
    assert not out.exists()


def test_all_bad_hyperparameters_named_at_once_and_out_required(tmp_path):
    with pytest.raises(UserError) as err:
        train(small(tmp_path / "r", learning_rate=-1.0, batch_size=0))
    assert "--learning-rate" in str(err.value) and "--batch-size" in str(err.value)
    with pytest.raises(UserError, match="--out DIR is required"):
        train(TrainConfig())


def test_train_args_build_a_command_line_parser():
    parser = argparse.ArgumentParser()
    add_dataclass_args(parser, TrainArgs)
    ns = parser.parse_args(["--method", "hddqn-pid", "--noise", "--episodes", "50", "--seed",
                            "3", "--out", "d", "--resume", "--learning-rate", "0.001",
                            "--epsilon-schedule", "episode"])
    a = TrainArgs(**{f.name: getattr(ns, f.name) for f in dataclasses.fields(TrainArgs)})
    assert (a.method, a.noise, a.episodes, a.seed, a.out, a.resume) == ("hddqn-pid", True, 50,
                                                                        3, "d", True)
    assert a.learning_rate == 0.001 and a.epsilon_schedule == "episode" and a.gains is None


def test_training_episode_seeds_never_meet_evaluation_seeds():
    seeds = [episode_seed(0, k) for k in range(2000)]
    assert len(set(seeds)) == 2000 and min(seeds) >= 2 ** 31 and max(seeds) < 2 ** 32
    assert episode_seed(0, 5) == episode_seed(0, 5) != episode_seed(1, 5)
