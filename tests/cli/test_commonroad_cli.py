"""Bad CommonRoad scenario files are refused in one line with exit 2 (skipped and listed in a
folder, unless --strict); evaluate --scenario FILE.xml writes the per-episode records; a
checkpoint of another observation size is refused in one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrl_mujoco.cli import main

ROOT = Path(__file__).resolve().parents[2]
SET = ROOT / "mjcf_scenes" / "commonroad"
SIMPLE = SET / "ZAM_Tutorial-1_1_T-1.xml"


def _edited(tmp_path: Path, old: str, new: str, name: str = "edited.xml") -> Path:
    text = SIMPLE.read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("case", ["malformed", "no_problem", "off_road", "version", "missing"])
def test_bad_scenario_files_exit_2_with_one_line(tmp_path, capsys, case):
    text = SIMPLE.read_text()
    if case == "malformed":
        path = tmp_path / "bad.xml"
        path.write_text(text[:len(text) // 2])
        expect = "malformed XML"
    elif case == "no_problem":
        start, end = text.index("<planningProblem"), text.index("</planningProblem>")
        path = tmp_path / "bad.xml"
        path.write_text(text[:start] + text[end + len("</planningProblem>"):])
        expect = "no planning problem"
    elif case == "off_road":
        path = _edited(tmp_path, "<x>15</x>\n          <y>0</y>", "<x>15</x>\n          <y>40</y>",
                       "bad.xml")
        expect = "off the road"
    elif case == "version":
        path = _edited(tmp_path, 'commonRoadVersion="2020a"', 'commonRoadVersion="1999z"',
                       "bad.xml")
        expect = "unknown file version"
    else:
        path = tmp_path / "absent.xml"
        expect = "no such file"
    out = tmp_path / "metrics.json"
    code = main(["evaluate", "--scenario", str(path), "--episodes", "1", "--quiet",
                 "--json", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and str(path) in err[0] and expect in err[0]
    assert not out.exists()


def test_evaluate_writes_per_episode_records(tmp_path, capsys):
    out = tmp_path / "metrics.json"
    assert main(["evaluate", "--scenario", str(SIMPLE), "--episodes", "2", "--quiet",
                 "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())
    assert metrics["episodes"] == 2 and metrics["goal_rate"] == 100.0
    rec = metrics["per_episode"][0]
    assert rec["scenario_id"] == "ZAM_Tutorial-1_1_T-1" and rec["termination"] == "goal"
    assert (rec["start_x"], rec["start_y"]) == (15.0, 0.0)
    assert rec["start_speed"] == pytest.approx(22.0, abs=1e-6)
    assert set(rec) >= {"min_ttc_s", "min_thw_s"}


def _folder_with_a_bad_file(tmp_path: Path) -> tuple[Path, Path]:
    folder = tmp_path / "files"
    folder.mkdir()
    (folder / "a_good.xml").write_text(SIMPLE.read_text())
    bad = folder / "b_bad.xml"
    bad.write_text(SIMPLE.read_text()[:1000])
    return folder, bad


def test_a_folder_with_one_bad_file_runs_the_rest_and_names_it(tmp_path, capsys):
    folder, bad = _folder_with_a_bad_file(tmp_path)
    out = tmp_path / "metrics.json"
    assert main(["evaluate", "--scenario", str(folder), "--episodes", "2", "--quiet",
                 "--json", str(out)]) == 0
    metrics = json.loads(out.read_text())
    assert metrics["scenario_files"] == [str(folder / "a_good.xml")]
    assert len(metrics["skipped"]) == 1
    assert metrics["skipped"][0]["file"] == str(bad)
    assert "malformed XML" in metrics["skipped"][0]["reason"]
    assert [r["termination"] for r in metrics["per_episode"]] == ["goal", "goal"]
    assert "(1 skipped: cannot be used)" in capsys.readouterr().out


def test_bench_on_a_folder_skips_a_bad_file_and_names_it(tmp_path, capsys):
    folder, bad = _folder_with_a_bad_file(tmp_path)
    out = tmp_path / "bench.json"
    assert main(["bench", "--scenario", str(folder), "--episodes", "1", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert [r["scenario_id"] for r in figures["scenarios"]] == ["ZAM_Tutorial-1_1_T-1"]
    assert [s["file"] for s in figures["skipped"]] == [str(bad)]


def test_strict_stops_at_the_first_bad_file_with_exit_2(tmp_path, capsys):
    folder, bad = _folder_with_a_bad_file(tmp_path)
    out = tmp_path / "metrics.json"
    code = main(["evaluate", "--scenario", str(folder), "--episodes", "1", "--quiet",
                 "--strict", "--json", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and str(bad) in err[0] and "malformed XML" in err[0]
    assert not out.exists()


def _checkpoint_of_39_values(tmp_path: Path) -> Path:
    """results/commonroad/agent/policy.pt cut to a 39-value observation (the inputs 39 and 40
    left out of its networks), as a run of an env without the goal window would be."""
    import torch

    ckpt = torch.load(ROOT / "results" / "commonroad" / "agent" / "policy.pt",
                      weights_only=False)
    size = ckpt["obs_size"]
    ckpt["obs_size"], ckpt["obs_scale"] = 39, list(ckpt["obs_scale"])[:39]
    for level in ckpt["agent"]["levels"].values():
        for key, value in level["online"].items():
            # The input weights: the observation's values, then (the planner's) the option.
            if key in ("input_scale", "lstm.weight_ih_l0") and value.shape[-1] >= size:
                keep = [*range(39), *range(size, value.shape[-1])]
                level["online"][key] = value[..., keep].clone()
    path = tmp_path / "policy39.pt"
    torch.save(ckpt, path)
    return path


def test_a_checkpoint_trained_on_39_observation_values_is_refused_in_one_line(tmp_path, capsys):
    from hrl_mujoco.agent.greedy import load_checkpoint_policy

    agent = _checkpoint_of_39_values(tmp_path)
    assert load_checkpoint_policy(agent).obs_size == 39  # a checkpoint that loads
    out = tmp_path / "metrics.json"
    code = main(["evaluate", "--scenario", str(SIMPLE), "--checkpoint", str(agent), "--episodes",
                 "1", "--quiet", "--json", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    want = (f"hrl-mujoco: error: checkpoint {agent} was trained on observations of 39 values; "
            "this env gives 41: train again")
    assert err == [want]
    assert not out.exists()
