"""Benchmark reports on sets of scenario files: the table by scenario family and ending, the
set summary, and the fidelity list (where vehicle models part), from the records alone.

A record is one file driven once by one vehicle model (``dynamics``) under one traffic mode
(``traffic``): the per-episode record's fields (``scenario_id``, ``termination``, ...), the
file's ``family``, and ``trace``: the ego at the file's time steps as columns of equal length
(``time_step``, ``x``, ``y``, ``yaw``, ``speed``, ``lateral_speed``, ``yaw_rate``, ``steer``)
with the file's time step ``dt`` [s]. A record of a file that could not be read has
``skipped`` (the reason) and no ending; one whose run failed has ``error``.

Pure functions: records in, numbers and text out; nothing of hrl_mujoco imported.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

ERROR = "error"  # the ending column of records whose run failed
# The fidelity list's thresholds: where the paths part, and the score gap that counts.
DEVIATION_M = 0.5  # m, path deviation between two models at one of the file's time steps
SCORE_GAP = 10.0  # points of the 0-100 score
TRACE_FIELDS = ("time_step", "x", "y", "yaw", "speed", "lateral_speed", "yaw_rate", "steer")

Record = Mapping[str, Any]


def family(file_name: str) -> str:
    """The scenario family of a CommonRoad file name: its country_location part
    ('USA_US101-6_1_T-1.xml' -> 'USA_US101'; a cooperative 'C-' prefix is dropped); the
    name's stem where it does not follow CommonRoad's naming."""
    name = re.split(r"[\\/]", file_name)[-1]
    name = re.sub(r"\.xml(\.gz)?$", "", name, flags=re.IGNORECASE)
    name = name.removeprefix("C-")
    match = re.match(r"([A-Z]{3}_[^-]+)-", name)
    return match.group(1) if match else name


def ending(record: Record) -> str | None:
    """A record's ending: its termination, ``error`` for a failed run, None for a skipped
    file."""
    if record.get("skipped"):
        return None
    return ERROR if record.get("error") else record.get("termination")


def group_key(record: Record) -> str:
    """'model/traffic': the model and traffic mode a record ran under."""
    return f"{record['dynamics']}/{record['traffic']}"


def _counts(records: Sequence[Record], endings: Sequence[str]) -> dict[str, Any]:
    """Files, ending counts (every one of ``endings``, then ``error`` and any other ending),
    the mean score where records carry ``score`` and the at-fault collisions where they carry
    ``at_fault`` (None where none does)."""
    driven = [r for r in records if ending(r) is not None]
    counts = Counter(ending(r) for r in driven)
    names = list(endings) + sorted(e for e in counts if e not in endings)
    scores = [r["score"] for r in driven if r.get("score") is not None]
    fault = [r for r in driven if r.get("at_fault") is not None]
    return {"files": len(driven), "endings": {e: counts.get(e, 0) for e in names},
            "mean_score": sum(scores) / len(scores) if scores else None,
            "scored": len(scores),
            "at_fault_collisions": (sum(1 for r in fault if r["at_fault"]
                                        and r.get("termination") == "collision")
                                    if fault else None)}


def set_summary(records: Sequence[Record], endings: Sequence[str]) -> dict[str, Any]:
    """Per model and traffic mode ('model/traffic', in the records' order): the set's counts
    (files, endings, mean score, at-fault collisions) and the same per family (sorted)."""
    groups: dict[str, list[Record]] = {}
    for r in records:
        groups.setdefault(group_key(r), []).append(r)
    out = {}
    for key, rows in groups.items():
        families: dict[str, list[Record]] = {}
        for r in rows:
            if ending(r) is not None:
                families.setdefault(r["family"], []).append(r)
        out[key] = {**_counts(rows, endings),
                    "by_family": {f: _counts(families[f], endings) for f in sorted(families)}}
    return out


def skipped_files(records: Sequence[Record]) -> list[dict[str, str]]:
    """Each file that could not be read, once, with its reason (in the records' order)."""
    seen: dict[str, str] = {}
    for r in records:
        if r.get("skipped") and r["file"] not in seen:
            seen[r["file"]] = r["skipped"]
    return [{"file": f, "reason": why} for f, why in seen.items()]


def failed_runs(records: Sequence[Record]) -> list[dict[str, str]]:
    """Each run that failed on a readable file: file, model, traffic mode, reason."""
    return [{"file": r["file"], "dynamics": r["dynamics"], "traffic": r["traffic"],
             "reason": r["error"]} for r in records if r.get("error") and not r.get("skipped")]


def _num(value: Any, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def table_markdown(summary: Mapping[str, Any], skipped: Sequence[Mapping[str, str]],
                   failed: Sequence[Mapping[str, str]] = ()) -> str:
    """The table by family x ending for each model and traffic mode (``set_summary``), with
    the mean score and at-fault collision columns where records carry them, then the skipped
    files and the failed runs with their reasons."""
    lines: list[str] = []
    for key, group in summary.items():
        model, traffic = key.split("/", 1)
        names = [e for e, n in group["endings"].items()
                 if n or e != ERROR]  # the error column only where a run failed
        extra = ([("mean score", "mean_score")] if group["mean_score"] is not None else []) + (
            [("at-fault collisions", "at_fault_collisions")]
            if group["at_fault_collisions"] is not None else [])
        lines += [f"### {model}, {traffic} traffic: {group['files']} files", "",
                  "| family | files | " + " | ".join(names + [h for h, _ in extra]) + " |",
                  "|---|---:|" + "---:|" * (len(names) + len(extra))]
        rows = [*group["by_family"].items(), ("**all**", group)]
        for name, row in rows:
            cells = [str(row["endings"].get(e, 0)) for e in names]
            cells += [_num(row[k]) for _, k in extra]
            lines.append(f"| {name} | {row['files']} | " + " | ".join(cells) + " |")
        if group["mean_score"] is None:
            lines += ["", "The records carry no score."]
        if group["at_fault_collisions"] is None:
            lines += ["", "The records carry no at-fault verdict."]
        lines.append("")
    lines += [f"### Skipped files: {len(skipped)}", ""]
    lines += [f"- {s['file']}: {s['reason']}" for s in skipped] or ["None."]
    if failed:
        lines += ["", f"### Failed runs: {len(failed)}", ""]
        lines += [f"- {f['file']} ({f['dynamics']}, {f['traffic']}): {f['reason']}"
                  for f in failed]
    return "\n".join(lines) + "\n"


def sideslip(speed: float, lateral_speed: float) -> float:
    """The centre of mass's sideslip angle [rad]: its velocity against the heading."""
    return math.atan2(lateral_speed, max(speed, 1e-9))


def distance_to_path(x: float, y: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """The distance [m] from (x, y) to the polyline through (xs, ys)."""
    if len(xs) == 1:
        return math.hypot(x - xs[0], y - ys[0])
    best = math.inf
    for k in range(len(xs) - 1):
        ax, ay, bx, by = xs[k], ys[k], xs[k + 1], ys[k + 1]
        dx, dy = bx - ax, by - ay
        length_sq = dx * dx + dy * dy
        t = 0.0 if length_sq == 0.0 else min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy)
                                                      / length_sq))
        best = min(best, math.hypot(x - ax - t * dx, y - ay - t * dy))
    return best


def _states_at(a: Mapping[str, Sequence[float]], b: Mapping[str, Sequence[float]], i: int,
               j: int, first: int, dt: float) -> dict[str, Any]:
    """Two models' states at one common time step (a's index i, b's j): the time since the
    first common step [s], the gap between their positions [m] and its parts along and across
    a's heading, each model's sideslip [rad], and the lateral-speed, speed, yaw and steering
    gaps (b - a)."""
    dx, dy = b["x"][j] - a["x"][i], b["y"][j] - a["y"][i]
    c, s = math.cos(a["yaw"][i]), math.sin(a["yaw"][i])
    yaw_gap = (b["yaw"][j] - a["yaw"][i] + math.pi) % (2.0 * math.pi) - math.pi
    return {"time_step": int(a["time_step"][i]), "time_s": (int(a["time_step"][i]) - first) * dt,
            "gap_m": math.hypot(dx, dy), "along_m": c * dx + s * dy, "across_m": -s * dx + c * dy,
            "sideslip_rad": [sideslip(a["speed"][i], a["lateral_speed"][i]),
                             sideslip(b["speed"][j], b["lateral_speed"][j])],
            "lateral_speed_gap_mps": b["lateral_speed"][j] - a["lateral_speed"][i],
            "speed_gap_mps": b["speed"][j] - a["speed"][i], "yaw_gap_rad": yaw_gap,
            "steer_gap_rad": b["steer"][j] - a["steer"][i]}


def where_paths_part(a: Mapping[str, Sequence[float]], b: Mapping[str, Sequence[float]],
                     dt: float, deviation_m: float = DEVIATION_M) -> dict[str, Any]:
    """Two models' traces of one file compared at their common time steps. The path
    deviation at a step is the distance from b's position to a's driven path (the polyline
    through a's positions), so a model that only runs ahead or behind on the same path does
    not part. ``parted`` and the two states (``_states_at``) with ``deviation_m`` at the
    first step where it passes ``deviation_m``; where it never does, the states at the last
    common step and the largest deviation. ``common_steps``: how many steps both hold."""
    index_b = {int(t): k for k, t in enumerate(b["time_step"])}
    common = [(i, index_b[int(t)]) for i, t in enumerate(a["time_step"]) if int(t) in index_b]
    out: dict[str, Any] = {"common_steps": len(common), "parted": False}
    if not common:
        return out
    first = int(a["time_step"][common[0][0]])
    largest = 0.0
    for i, j in common:
        dev = distance_to_path(b["x"][j], b["y"][j], a["x"], a["y"])
        largest = max(largest, dev)
        if dev > deviation_m:
            return {**out, "parted": True, "deviation_m": dev,
                    **_states_at(a, b, i, j, first, dt)}
    return {**out, "deviation_m": largest, **_states_at(a, b, *common[-1], first, dt)}


def cause_text(part: Mapping[str, Any], models: Sequence[str],
               deviation_m: float = DEVIATION_M,
               end_sideslip: Sequence[float | None] | None = None) -> str:
    """One line saying where and how two models part (``where_paths_part``), and their
    sideslips at their ends where given."""
    a, b = models
    if not part["common_steps"]:
        return "no common time steps"
    slip_a, slip_b = part["sideslip_rad"]
    state = (f"sideslip {a} {slip_a:.3f} rad, {b} {slip_b:.3f} rad; lateral speed {b} - {a} "
             f"{part['lateral_speed_gap_mps']:+.2f} m/s, speed {part['speed_gap_mps']:+.2f} "
             f"m/s, yaw {part['yaw_gap_rad']:+.3f} rad")
    if part["parted"]:
        text = (f"paths part at {part['time_s']:.1f} s (step {part['time_step']}: {b} "
                f"{part['deviation_m']:.2f} m from {a}'s path; positions "
                f"{part['along_m']:+.2f} m along, {part['across_m']:+.2f} m across {a}'s "
                f"heading): {state}")
    else:
        text = (f"paths within {deviation_m:g} m over {part['common_steps']} common steps "
                f"(largest {part['deviation_m']:.2f} m); at the last, {part['time_s']:.1f} s: "
                f"{state}")
    if end_sideslip is not None and None not in end_sideslip:
        text += (f"; at their ends: sideslip {a} {end_sideslip[0]:.3f} rad, {b} "
                 f"{end_sideslip[1]:.3f} rad")
    return text


def end_sideslip(record: Record) -> float | None:
    """The sideslip [rad] of the ego's state at the episode's end (``end_state``)."""
    end = record.get("end_state")
    return None if not end else sideslip(end["speed"], end["lateral_speed"])


def fidelity_list(records: Sequence[Record], models: Sequence[str],
                  deviation_m: float = DEVIATION_M,
                  score_gap: float = SCORE_GAP) -> list[dict[str, Any]]:
    """The files whose ending, or score by more than ``score_gap``, differs between a model
    and the reference model (the first of ``models`` a file has a record of) under the same
    traffic mode, each with where the two models' paths part (``where_paths_part``). In the
    records' order of files and traffic modes, then ``models``' order."""
    runs: dict[tuple[str, str], dict[str, Record]] = {}
    for r in records:
        if ending(r) not in (None, ERROR):
            runs.setdefault((r["file"], r["traffic"]), {})[r["dynamics"]] = r
    out = []
    for (file, traffic), by_model in runs.items():
        present = [m for m in models if m in by_model]
        if len(present) < 2:
            continue
        ref = by_model[present[0]]
        for model in present[1:]:
            other = by_model[model]
            endings_differ = ref["termination"] != other["termination"]
            scores = (ref.get("score"), other.get("score"))
            score_differs = None not in scores and abs(scores[1] - scores[0]) > score_gap
            if not (endings_differ or score_differs):
                continue
            part = where_paths_part(ref["trace"], other["trace"], ref["dt"], deviation_m)
            pair = (present[0], model)
            slips = [end_sideslip(ref), end_sideslip(other)]
            out.append({"file": file, "family": ref["family"],
                        "scenario_id": ref["scenario_id"], "traffic": traffic,
                        "models": list(pair),
                        "endings": [ref["termination"], other["termination"]],
                        "time_s": [ref["time_s"], other["time_s"]],
                        "scores": list(scores) if None not in scores else None,
                        "part": part, "end_sideslip_rad": slips,
                        "cause": cause_text(part, pair, deviation_m, slips)})
    return out


def fidelity_markdown(entries: Sequence[Mapping[str, Any]], deviation_m: float = DEVIATION_M,
                      score_gap: float = SCORE_GAP, note: str = "") -> str:
    """The fidelity list as a markdown table: file, traffic, the two models' endings and end
    times, where their paths part and how (the sideslips and the lateral-speed gap there, or
    at the last common step where the paths never part)."""
    intro = (f"Files whose ending (or score, by more than {score_gap:g} points) differs "
             f"between a model and the reference model under the same traffic mode: "
             f"{len(entries)}. Where: the first of the file's time steps at which the other "
             f"model is more than {deviation_m:g} m from the reference's driven path; the "
             f"sideslips and the lateral-speed gap there, or at the last common step where "
             f"it never is.")
    lines = [intro, ""] + ([note, ""] if note else [])
    if not entries:
        return "\n".join(lines + ["None."]) + "\n"
    header = ("| file | traffic | models | endings | end [s] | parted at [s] | sideslip [rad] "
              "| lateral speed gap [m/s] | cause |")
    lines += [header, "|---|---|---|---|---|---:|---|---:|---|"]
    for e in entries:
        p = e["part"]
        at = _num(p.get("time_s")) if p["parted"] else "-"
        slip = " / ".join(f"{s:.3f}" for s in p.get("sideslip_rad", ()))
        gap = _num(p.get("lateral_speed_gap_mps"), 2)
        lines.append(f"| {e['scenario_id']} | {e['traffic']} | {' / '.join(e['models'])} | "
                     f"{' / '.join(str(x) for x in e['endings'])} | "
                     f"{' / '.join(_num(t, 2) for t in e['time_s'])} | {at} | {slip} | {gap} | "
                     f"{e['cause']} |")
    return "\n".join(lines) + "\n"
