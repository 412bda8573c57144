"""The Table I grid: intervals with known answers, claims, both runners, resuming."""

import json
import math

import pytest

from hrl_mujoco.cli.main import main
from hrl_mujoco.eval import table_report
from hrl_mujoco.eval.statistics import bootstrap_ci, bootstrap_difference, verdict


def test_bootstrap_intervals_over_seeds():
    # Five seeds: the interval of the mean lies between the smallest and largest seed.
    mean, lo, hi = bootstrap_ci([96.0, 97.5, 99.0, 100.0, 98.5])
    assert mean == pytest.approx(98.2) and 96.0 <= lo < mean < hi <= 100.0
    assert bootstrap_ci([100.0] * 5) == (100.0, 100.0, 100.0)  # a rate stays inside [0, 100]
    assert bootstrap_ci([42.0]) == (42.0, 42.0, 42.0)
    assert math.isnan(bootstrap_ci([None, math.nan])[0])
    # The same values give the same interval (fixed resampling seed).
    assert bootstrap_ci([1.0, 2.0, 4.0]) == bootstrap_ci([1.0, 2.0, 4.0])


def test_difference_verdicts():
    assert verdict(bootstrap_difference([99, 100, 99, 100, 99], [90, 92, 91, 89, 90])) == "holds"
    assert verdict(bootstrap_difference([90, 92, 91], [99, 100, 99])) == "does not hold"
    # One seed on a side: a zero-width "interval" would decide a claim on one training run.
    assert verdict(bootstrap_difference([1.5], [0.0, 0.0, 0.0])).startswith("undecided")
    assert verdict(bootstrap_difference([97, 99, 95, 100], [96, 98, 99, 94])) == \
        "not significant"


def row(method, noise, success, invasion=(0.0,) * 5, convergence=(500.0,) * 5,
        jerk=(0.5,) * 5, long_jerk=(0.8,) * 5):
    values = {key: [0.0] * 5 for key, _, _ in table_report.COLUMNS}
    values.update(success_rate=list(success), lane_invasion_rate=list(invasion),
                  convergence_episode=list(convergence), jerk_lat_rms=list(jerk),
                  jerk_long_rms=list(long_jerk))
    r = {"method": method, "noise": noise, "seeds": 5, "values": values}
    for key, vals in values.items():
        r[key] = bootstrap_ci(vals)
    return r


def test_claims_are_judged_on_the_bootstrap_of_the_difference():
    rows = [row("ddqn-pid", False, (90, 91, 89, 90, 92), convergence=(900, 950, 880, 920, 910)),
            row("hddqn", False, (95, 94, 96, 95, 97), invasion=(12, 15, 9, 14, 11),
                jerk=(2.0, 2.1, 1.9, 2.2, 2.0), long_jerk=(0.5, 0.6, 0.4, 0.5, 0.55)),
            row("hddqn-pid", False, (99, 99.5, 98.5, 99, 100)),
            row("hddqn-pid", True, (96, 97, 96.5, 95.5, 97)),
            row("slot-pid", True, (80, 81, 79, 82, 80)),
            row("hddqn-pid-lstm", False, (99, 99, 100, 99.5, 99)),
            row("hddqn-pid-lstm", True, (97, 96, 97.5, 96.5, 96))]
    verdicts = {claim: v for claim, v, _ in table_report.check_claims(rows)}
    assert verdicts["PID rows show no lane invasions while direct control does (no noise)"] == \
        "holds"
    assert verdicts["PID tracking is smoother than direct control: lateral jerk RMS (no noise)"] \
        == "holds"
    # Direct control with less longitudinal jerk than every PID row (0.5 vs 0.8 m/s^3).
    assert verdicts[("PID tracking is smoother than direct control: longitudinal jerk RMS "
                     "(no noise)")] == "does not hold"
    assert verdicts["the hierarchy beats flat DDQN on success (no noise)"] == "holds"
    assert verdicts["the hierarchy converges in fewer episodes than flat DDQN"] == "holds"
    assert verdicts["under noise the LSTM variant beats slot-pid on success"] == "holds"
    assert verdicts["under noise the LSTM variant beats hddqn-pid on success"] == \
        "not significant"
    rows[2] = row("hddqn-pid", False, (99,) * 5, invasion=(0, 0, 1, 0, 0))
    verdicts = {claim: v for claim, v, _ in table_report.check_claims(rows)}
    assert verdicts["PID rows show no lane invasions while direct control does (no noise)"] \
        .startswith("does not hold")


ARGS = ["--seeds", "1", "--episodes", "6", "--eval-episodes", "3",
        "--methods", "slot-pid,hddqn-pid", "--quiet", "--workers", "2"]


def table_rows(folder):
    return [line for line in (folder / "table.md").read_text().splitlines()
            if line.startswith(("| slot-pid", "| hddqn-pid"))]


@pytest.mark.slow
def test_small_grid_on_both_runners_gives_the_same_table_and_resumes(tmp_path):
    local, ray_dir = tmp_path / "local", tmp_path / "ray"
    assert main(["table", *ARGS, "--out", str(local)]) == 0
    for name in ("table.md", "table.csv", "cells.json", "training_curves.png"):
        assert (local / name).exists()
    cells = json.loads((local / "cells.json").read_text())["cells"]
    assert len(cells) == 4 and {c["cell"]["method"] for c in cells} == {"slot-pid", "hddqn-pid"}
    trained = next(c for c in cells if c["name"] == "hddqn-pid__clean__seed0")["training"]
    assert (trained["out"], trained["checkpoint"]) == ("cells/hddqn-pid__clean__seed0/run",
                                                       "cells/hddqn-pid__clean__seed0/run/checkpoint.pt")
    for written in [local / "cells.json", *local.glob("cells/*/cell.json"),
                    *local.glob("cells/*/run/config.json")]:
        record = json.loads(written.read_text())
        record.pop("command", None)  # the command line as given
        record.get("provenance", {}).pop("command", None)  # the same line, in the provenance
        assert str(tmp_path) not in json.dumps(record)  # no path of this machine
    pytest.importorskip("ray")
    assert main(["table", *ARGS, "--runner", "ray", "--out", str(ray_dir)]) == 0
    assert table_rows(local) == table_rows(ray_dir)
    # A rerun keeps the finished cells (their files are not rewritten).
    cell_file = next((local / "cells").glob("hddqn-pid__clean__seed0/cell.json"))
    stamp = cell_file.stat().st_mtime_ns
    assert main(["table", *ARGS, "--out", str(local)]) == 0
    assert cell_file.stat().st_mtime_ns == stamp


@pytest.mark.slow
def test_kept_weights_are_reevaluated_on_new_seeds_and_a_damaged_cell_is_recomputed(
        tmp_path, capsys):
    out = tmp_path / "grid"
    args = [*ARGS, "--workers", "1", "--out", str(out)]
    assert main(["table", *args]) == 0
    trained = out / "cells" / "hddqn-pid__clean__seed0"
    assert (trained / "policy.pt").stat().st_size < 200_000  # the weights alone
    first = json.loads((trained / "cell.json").read_text())["metrics"]
    assert first["seed"] == 0
    assert main(["table", *args, "--reevaluate", "--eval-seed", "5000"]) == 0
    again = json.loads((trained / "reevaluated_seed5000.json").read_text())["metrics"]
    assert again["seed"] == 5000 and again["episodes"] == first["episodes"]
    assert (out / "table_reevaluated_seed5000.md").exists()
    # A truncated cell.json: recomputed from the kept weights, not a JSON error.
    text = (trained / "cell.json").read_text()
    (trained / "cell.json").write_text(text[:90])
    capsys.readouterr()
    assert main(["table", *args]) == 0
    assert "is damaged: recomputing it" in capsys.readouterr().err
    assert json.loads((trained / "cell.json").read_text())["metrics"] == first | {
        "wall_seconds": json.loads((trained / "cell.json").read_text())["metrics"]["wall_seconds"]}


def test_a_grid_folder_with_other_settings_is_refused(tmp_path, capsys):
    out = tmp_path / "grid"
    out.mkdir()
    (out / "grid.json").write_text(json.dumps({"episodes": 1}))
    assert main(["table", "--out", str(out), "--methods", "slot-pid", "--quiet"]) == 2
    assert "other settings" in capsys.readouterr().err


def test_unknown_method_is_refused(tmp_path, capsys):
    assert main(["table", "--out", str(tmp_path / "x"), "--methods", "slot-pid,magic"]) == 2
    assert "unknown method 'magic'" in capsys.readouterr().err


class FakeEvaluate:
    """Stands in for studies.evaluation.evaluate: known metrics per call, the calls recorded."""

    def __init__(self, success):
        self.success, self.calls = list(success), []

    def __call__(self, env_fn, policy, episodes, seed, progress=True, desc="", detailed=False):
        self.calls.append({"episodes": episodes, "seed": seed, "desc": desc})
        return {key: 0.0 for key, _, _ in table_report.COLUMNS} | {
            "success_rate": self.success[len(self.calls) - 1], "seed": seed}


def test_a_rule_cell_is_evaluated_on_its_seeds_and_kept(tmp_path, monkeypatch):
    from hrl_mujoco.studies import evaluation
    from hrl_mujoco.studies.table import Cell, GridSettings, run_cell

    fake = FakeEvaluate([92.5])
    monkeypatch.setattr(evaluation, "evaluate", fake)
    settings = GridSettings(episodes=6, eval_episodes=7, eval_seed=100, noise_std=0.3)
    cell = Cell("slot-pid", True, 2)
    result = run_cell(cell, settings, str(tmp_path))
    assert cell.name == "slot-pid__noise__seed2"
    assert fake.calls == [{"episodes": 7, "seed": 100 + 2 * 7, "desc": cell.name}]
    assert result["metrics"]["success_rate"] == 92.5 and result["noise_std"] == 0.3
    assert result["cell"] == {"method": "slot-pid", "noise": True, "seed": 2}
    assert result["training"] == {} and result["curve"] == []
    assert run_cell(cell, settings, str(tmp_path)) == result and len(fake.calls) == 1


def test_the_table_is_written_from_kept_cells(tmp_path, monkeypatch):
    from hrl_mujoco.studies import evaluation
    from hrl_mujoco.studies.table import Cell, GridSettings, run_cell, run_table

    settings = GridSettings(episodes=6, eval_episodes=3)
    monkeypatch.setattr(evaluation, "evaluate", FakeEvaluate([90.0, 100.0, 60.0, 80.0]))
    for cell in (Cell("slot-pid", False, 0), Cell("slot-pid", False, 1),
                 Cell("slot-pid", True, 0), Cell("slot-pid", True, 1)):
        run_cell(cell, settings, str(tmp_path))
    summary = run_table(str(tmp_path), ["slot-pid"], 2, settings, "local", 1, None,
                        report_only=True, progress=False, command="table")
    assert summary["cells"] == 4
    rows = {r["noise"]: r for r in json.loads((tmp_path / "cells.json").read_text())["rows"]}
    assert rows[False]["values"]["success_rate"] == [90.0, 100.0]
    assert rows[False]["success_rate"][0] == pytest.approx(95.0)
    assert rows[True]["success_rate"][0] == pytest.approx(70.0)
    csv = (tmp_path / "table.csv").read_text()
    assert "95.0" in csv and "70.0" in csv


def test_a_claim_holds_only_where_the_bootstrap_and_welch_agree():
    from hrl_mujoco.eval.statistics import judge, welch_p

    # By hand: means 99.4 and 91.6, variances 0.3 and 7.3, so t = 7.8 / sqrt(1.52) = 6.327 on
    # Welch-Satterthwaite's 4.33 degrees of freedom: p = 0.0024 (two-sided).
    assert welch_p([99, 100, 99, 100, 99], [90, 92, 91, 89, 96]) == pytest.approx(0.00244, abs=5e-5)
    assert judge([99, 100, 99, 100, 99], [90, 92, 91, 89, 96]).verdict == "holds"
    assert judge([90, 92, 91, 89, 96], [99, 100, 99, 100, 99]).verdict == "does not hold"
    # Five invasions in 1000 episodes (seeds 0, 0, 0.5, 1.5, 0.5 %) against none: the bootstrap
    # interval [+0.1, +1.0] excludes zero, Welch's p is 0.14: marginal.
    j = judge([0, 0, 0.5, 1.5, 0.5], [0.0] * 5)
    assert j.bootstrap == "holds" and j.welch_p == pytest.approx(0.142, abs=1e-3)
    # Difference 0.5, variances 0.375 and 0: at n seeds t is noncentral with 0.5 / sqrt(0.375 /
    # n) on n - 1 degrees of freedom; its power passes 0.8 at n = 14 (0.771 at 13, 0.806 at 14).
    assert j.verdict == "marginal" and j.seeds_needed == 14
    assert "Welch p = 0.142; about 14 seeds per row would decide it" in j.text("a - b")
    assert judge([1.0] * 5, [1.0] * 5).verdict == "not significant"  # no spread: bootstrap alone
