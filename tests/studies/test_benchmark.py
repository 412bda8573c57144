"""The benchmark runner on the committed scenario files (kinematic and single-track models:
fast): a record per file and model, a second run runs nothing and gives the same summary, a
killed run continues, a bad file is skipped and named."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.studies.benchmark import BenchmarkSettings, run_benchmark

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
FILES = [SET / "ZAM_Tutorial-1_1_T-1.xml", SET / "ZAM_Merge-1_1_T-1.xml"]
MODELS = ("kinematic", "single_track")


def _settings(**changes) -> BenchmarkSettings:
    return BenchmarkSettings(**{"models": MODELS, "traffic": ("replay",), "fields": {},
                                "seed": 0, **changes})


def _without_provenance(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "provenance"}


def _mtimes(out: Path) -> dict[str, int]:
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in (out / "units").rglob("*.json")}


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """A set of two good files and one that is not CommonRoad XML, run once."""
    folder = tmp_path_factory.mktemp("set")
    for f in FILES:
        shutil.copy(f, folder / f.name)
    (folder / "broken.xml").write_text("<commonRoad><lanelet")
    files = sorted(str(p) for p in folder.glob("*.xml"))
    out = tmp_path_factory.mktemp("bench") / "out"
    summary = run_benchmark(files, out, _settings(), workers=2, progress=False)
    return files, out, summary


def test_one_record_per_file_and_model_with_trace_and_solution(first):
    files, out, summary = first
    records = [json.loads(line) for line in (out / "records.jsonl").read_text().splitlines()]
    assert [(Path(r["file"]).name, r["dynamics"]) for r in records] == [
        (Path(f).name, m) for m in MODELS for f in files]
    driven = [r for r in records if not r.get("skipped")]
    assert len(driven) == 4
    for r in driven:
        assert r["termination"] in ("goal", "collision", "off_road", "loss_of_control",
                                    "physics", "timeout")
        assert r["family"] in ("ZAM_Tutorial", "ZAM_Merge") and r["traffic"] == "replay"
        assert len(r["trace"]["x"]) == len(r["trace"]["time_step"]) >= 2
        assert (out / r["solution_file"]).read_text().lstrip().startswith("<?xml")
    assert (out / "records.csv").read_text().splitlines()[0].startswith(
        "file,family,scenario_id,dynamics,traffic,method,seed,termination,start_speed")
    assert len((out / "records.csv").read_text().splitlines()) == 1 + len(records)
    assert summary["by_model"]["kinematic/replay"]["files"] == 2
    assert "### kinematic, replay traffic: 2 files" in (out / "table.md").read_text()
    assert json.loads((out / "summary.json").read_text())["provenance"]["wall_seconds"] > 0


def test_a_bad_file_is_skipped_and_named(first):
    files, out, summary = first
    broken = next(f for f in files if f.endswith("broken.xml"))
    assert [s["file"] for s in summary["skipped"]] == [broken]
    assert "malformed XML" in summary["skipped"][0]["reason"]
    assert f"- {broken}: " in (out / "table.md").read_text()
    assert summary["failed"] == []


def test_a_second_run_runs_nothing_and_gives_the_same_summary(first):
    files, out, summary = first
    before = _mtimes(out)
    again = run_benchmark(files, out, _settings(), workers=2, progress=False)
    assert _mtimes(out) == before
    assert _without_provenance(again) == _without_provenance(summary)
    assert again["provenance"]["resumed"] is True


def test_a_killed_run_continues_with_the_missing_unit_only(first, tmp_path):
    files, out, summary = first
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    lost = copy / "units" / "single_track_replay" / "ZAM_Merge-1_1_T-1.json"
    lost.unlink()
    before = _mtimes(copy)
    again = run_benchmark(files, copy, _settings(), workers=1, progress=False)
    after = _mtimes(copy)
    assert lost.exists() and {k: after[k] for k in before} == before
    assert _without_provenance(again) == _without_provenance(summary)


def test_a_folder_of_another_run_is_refused(first):
    files, out, _ = first
    with pytest.raises(UserError, match="other seed"):
        run_benchmark(files, out, _settings(seed=1), workers=1, progress=False)


def test_kept_units_follow_the_file_content_not_its_folder(first, tmp_path):
    files, out, summary = first
    moved = tmp_path / "moved"
    moved.mkdir()
    for f in files:
        shutil.copy(f, moved / Path(f).name)
    edited = moved / "ZAM_Merge-1_1_T-1.xml"
    edited.write_text(edited.read_text() + "\n<!-- edited -->\n")
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    before = _mtimes(copy)
    again = run_benchmark(sorted(str(p) for p in moved.glob("*.xml")), copy, _settings(),
                          workers=1, progress=False)
    after = _mtimes(copy)
    rerun = {k for k in before if after[k] != before[k]}
    assert rerun == {f"units/{m}_replay/ZAM_Merge-1_1_T-1.json" for m in MODELS}
    records = [json.loads(line) for line in (copy / "records.jsonl").read_text().splitlines()]
    assert {Path(r["file"]).parent for r in records} == {moved}
    assert again["by_model"] == summary["by_model"]


def test_the_first_runs_code_version_is_kept_and_a_changed_one_is_named(first, tmp_path):
    from hrl_mujoco.base.provenance import code_version
    from hrl_mujoco.studies.benchmark import earlier_code_version

    files, out, _ = first
    assert earlier_code_version(out) == code_version()
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    kept = json.loads((copy / "settings.json").read_text())
    (copy / "settings.json").write_text(json.dumps({**kept, "code_version": "git 0123abcd"}))
    # another code version is no other setting: the run goes on, keeping the units and the
    # version that made them
    run_benchmark(files, copy, _settings(), workers=1, progress=False)
    assert earlier_code_version(copy) == "git 0123abcd"
    assert earlier_code_version(tmp_path / "absent") is None
    # units kept from a run that recorded no version are not claimed for this code
    unrecorded = {k: v for k, v in kept.items() if k != "code_version"}
    (copy / "settings.json").write_text(json.dumps(unrecorded))
    run_benchmark(files, copy, _settings(), workers=1, progress=False)
    assert earlier_code_version(copy) is None


def test_the_cli_says_when_the_kept_units_were_made_by_other_code(first, tmp_path, capsys):
    from hrl_mujoco.cli.main import main

    files, out, _ = first
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    kept = json.loads((copy / "settings.json").read_text())
    (copy / "settings.json").write_text(json.dumps({**kept, "code_version": "git 0123abcd"}))
    good = [f for f in files if not f.endswith("broken.xml")]
    assert main(["benchmark", "--scenario", ",".join(good), "--dynamics", ",".join(MODELS),
                 "--traffic", "replay", "--method", "commonroad-rule", "--workers", "1",
                 "--out", str(copy), "--quiet"]) == 0
    assert "holds units made at git 0123abcd" in capsys.readouterr().err
