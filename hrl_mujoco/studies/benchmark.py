"""``hrl-mujoco benchmark``: every file of a set of CommonRoad scenario files driven once per
vehicle model and traffic mode, in parallel and resumably, with the tables of the set.

A unit is one file x model x traffic mode (hrl_mujoco/studies/benchmark_unit.py): it reads
the file and builds its scene itself (the env reads the file it is given), keeps its record in
``DIR/units/<model>_<traffic>/<name>.json`` and its solution file in
``DIR/solutions/<model>_<traffic>/<name>.xml``. ``run_benchmark`` writes into ``DIR``:

- ``records.jsonl`` (every field, the trace too) and ``records.csv`` (the scalar fields; the
  feasibility as ``feasible_KS`` / ``feasible_ST``): one record per file, model and traffic
  mode, in the order traffic mode, model, file;
- ``table.md``: per model and traffic mode a table by scenario family x ending (the mean score
  and at-fault collisions where records carry them), the skipped files and the failed runs;
- ``fidelity.md``: the files whose ending (or score) differs between a model and the
  reference model (the first of ``models``) under the same traffic mode, with where their
  paths part (eval/benchmark_report.py);
- ``summary.json``: all of it as numbers, the settings, and the provenance record (the
  command, the wall time, ``resumed`` where earlier units were found);
- ``settings.json``: what every unit in ``DIR`` was run with; a later run into ``DIR`` with
  other settings is refused (models, traffic modes and files may differ). It also records the
  code version of the first run into ``DIR``: a later run keeps the units already there, and
  where the code has changed since, the CLI says that they are stale.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import json_safe, read_json, write_json, write_text
from hrl_mujoco.base.provenance import code_version, provenance
from hrl_mujoco.eval.benchmark_report import (
    DEVIATION_M,
    SCORE_GAP,
    failed_runs,
    fidelity_list,
    fidelity_markdown,
    set_summary,
    skipped_files,
    table_markdown,
)
from hrl_mujoco.studies.benchmark_unit import UnitSpec, run_unit
from hrl_mujoco.studies.commonroad_study import TERMINATIONS
from hrl_mujoco.studies.runner import Unit, run_units

TRAFFIC_MODES = ("replay", "reactive")
METHOD = "commonroad-rule"
WHEEL_SLIP_NOTE = ("Wheel slip is not compared: the MuJoCo chassis computes each tyre's slip "
                   "ratio and angle, but the env's driven states (x, y, yaw, speed, lateral "
                   "speed, yaw rate, steer) do not record them.")
# records.csv: these columns first, then the other scalar fields by name.
CSV_FIRST = ("file", "family", "scenario_id", "dynamics", "traffic", "method", "seed",
             "termination", "start_speed", "time_s", "min_ttc_s", "min_thw_s", "score",
             "at_fault", "skipped", "error")


@dataclasses.dataclass(frozen=True)
class BenchmarkSettings:
    models: tuple[str, ...]  # vehicle models, the first the fidelity list's reference
    traffic: tuple[str, ...]  # traffic modes
    fields: dict[str, Any]  # scenario fields of every unit (vehicle, --set values)
    seed: int = 0  # every file's episode seed
    checkpoint: str | None = None  # a run trained on scenario files; None: the rule
    method: str = METHOD  # the method's label
    safety_layer: bool = False  # the checkpoint's actions through agent/safety_layer.py

    def kept(self) -> dict[str, Any]:
        """What every unit of a folder must share (settings.json)."""
        return {"method": self.method, "checkpoint": self.checkpoint, "seed": self.seed,
                "fields": self.fields, **({"safety_layer": True} if self.safety_layer else {})}


def unit_names(files: list[str]) -> list[str]:
    """A name per file for its unit and solution files: the file's name without .xml, with
    a short hash of its resolved path where two files of the set share a name."""
    stems = [Path(f).name.removesuffix(".gz").removesuffix(".xml") for f in files]
    twice = {s for s, n in Counter(stems).items() if n > 1}
    return [s if s not in twice else
            f"{s}-{hashlib.sha1(str(Path(f).resolve()).encode()).hexdigest()[:8]}"
            for s, f in zip(stems, files)]


def plan_units(files: list[str], out: Path, settings: BenchmarkSettings) -> list[Unit]:
    """The units, in the order traffic mode, model, file."""
    fields = tuple(sorted(settings.fields.items()))
    units = []
    for traffic in settings.traffic:
        for model in settings.models:
            group = f"{model}_{traffic}"
            for file, name in zip(files, unit_names(files)):
                spec = UnitSpec(file, model, traffic, fields, settings.seed,
                                out / "units" / group / f"{name}.json",
                                out / "solutions" / group / f"{name}.xml", out,
                                settings.checkpoint, settings.method, settings.safety_layer)
                units.append(Unit(f"{name} {group}", (spec,), spec.done))
    return units


def check_files(files: list[str]) -> None:
    """--strict: every file read before anything runs; the first that cannot be is a
    UserError naming it."""
    from hrl_mujoco.envs.commonroad.reader import ScenarioFileError, read_scenario

    for f in files:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                read_scenario(f)
        except ScenarioFileError as exc:
            raise UserError(f"{exc} (--strict; without it the file is skipped)") from None


def check_folder(out: Path, settings: BenchmarkSettings) -> None:
    """``out`` is a folder or absent, and any earlier run in it had these settings."""
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    kept = out / "settings.json"
    if kept.exists():
        earlier = read_json(kept, "benchmark settings", "remove it or use another --out")
        earlier.pop("code_version", None)  # recorded, not required to match (below)
        now = json.loads(json.dumps(settings.kept()))
        if earlier != now:
            moved = [k for k in now if earlier.get(k) != now[k]]
            raise UserError(f"--out {out} holds a benchmark run with other {', '.join(moved)} "
                            f"(settings.json): use another --out")


def earlier_code_version(out: Path) -> str | None:
    """The code version (provenance's ``code_version``) that made the units already kept in
    ``out``, from its settings.json; None where there are none or it was not recorded. A run
    into ``out`` keeps those units as they are: where the code has changed since, they are
    stale (the CLI says so)."""
    kept = out / "settings.json"
    if not kept.exists() or not units_kept(out):
        return None
    return read_json(kept, "benchmark settings", "remove it or use another --out").get(
        "code_version")


def units_kept(out: Path) -> bool:
    """Whether ``out`` holds units of an earlier run."""
    return any((out / "units").glob("*/*.json"))


def csv_text(records: list[dict[str, Any]]) -> str:
    """The records' scalar fields (one level of dicts flattened: feasible_KS), CSV_FIRST
    first; lists and the trace left out."""
    rows = []
    for r in records:
        row: dict[str, Any] = {}
        for k, v in r.items():
            if isinstance(v, dict):
                row.update({f"{k}_{kk}": vv for kk, vv in v.items()
                            if not isinstance(vv, (dict, list))})
            elif not isinstance(v, list):
                row[k] = v
        rows.append(row)
    names = {k for row in rows for k in row}
    columns = [c for c in CSV_FIRST if c in names] + sorted(names - set(CSV_FIRST))
    text = io.StringIO()
    writer = csv.DictWriter(text, columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: "" if row.get(k) is None else row[k] for k in columns})
    return text.getvalue()


def summarise(records: list[dict[str, Any]], settings: BenchmarkSettings,
              files: list[str]) -> dict[str, Any]:
    """summary.json's content but the provenance."""
    fidelity = fidelity_list(records, settings.models)
    return {"method": settings.method, "checkpoint": settings.checkpoint, "seed": settings.seed,
            "models": list(settings.models), "traffic": list(settings.traffic),
            "fields": settings.fields, "files": len(files), "records": len(records),
            "by_model": set_summary(records, TERMINATIONS),
            "skipped": skipped_files(records), "failed": failed_runs(records),
            "fidelity": {"reference": settings.models[0], "deviation_m": DEVIATION_M,
                         "score_gap": SCORE_GAP, "wheel_slip": WHEEL_SLIP_NOTE,
                         "files": len({(e["file"], e["traffic"]) for e in fidelity}),
                         "entries": fidelity}}


def run_benchmark(files: list[str], out: str | Path, settings: BenchmarkSettings,
                  runner: str = "local", workers: int = 1, address: str | None = None,
                  progress: bool = True) -> dict[str, Any]:
    """Every unit not yet kept in ``out`` run, then the records and tables written (module
    docstring). Returns the summary; its provenance says whether earlier units were found
    (``resumed``: the run continued)."""
    out = Path(out)
    check_folder(out, settings)
    # The version that made the units: this code's for a new folder; for kept units the one
    # recorded with them, or none where an earlier run recorded none.
    made_by = earlier_code_version(out) if units_kept(out) else code_version()
    write_json(out / "settings.json", {**settings.kept(),
                                       **({"code_version": made_by} if made_by else {})})
    units = plan_units(files, out, settings)
    resumed = any(u.done.exists() for u in units)
    records = run_units(units, run_unit, runner, workers, address, progress,
                        desc="benchmark")
    write_text(out / "records.jsonl", "".join(json.dumps(json_safe(r), allow_nan=False) + "\n"
                                              for r in records))
    write_text(out / "records.csv", csv_text(records))
    summary = summarise(records, settings, files)
    write_text(out / "table.md", table_markdown(summary["by_model"], summary["skipped"],
                                                summary["failed"]))
    write_text(out / "fidelity.md", fidelity_markdown(
        summary["fidelity"]["entries"], note=f"Reference model: {settings.models[0]}. "
                                             f"{WHEEL_SLIP_NOTE}"))
    summary["provenance"] = provenance(resumed=resumed)
    write_json(out / "summary.json", summary)
    return summary
