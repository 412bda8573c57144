"""``hrl-mujoco sweep``: every policy over every combination of physics and sensing conditions.

A point is (policy, condition values); each is evaluated on the same seeded episodes, in
parallel on the runner (local pool or Ray), kept as ``points/<name>.json`` and skipped on a
rerun. Outputs (hrl_mujoco.eval.sweep_report): sweep.csv, sweep.md and heatmaps (PNG) of
success rate, collision rate and lateral jerk over the first two swept parameters (a line plot
when one parameter is swept).
"""

from __future__ import annotations

import hashlib
import itertools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import read_json, read_kept, save_figure, write_json, write_text
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.envs.config import CONDITION_FIELDS, ScenarioConfig
from hrl_mujoco.eval import sweep_report
from hrl_mujoco.studies.runner import Unit, run_units


def parse_param(text: str) -> tuple[str, list[float]]:
    """'NAME=V1,V2,...' -> (name, values), each value validated against the scenario config."""
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not name or not values.strip():
        raise ValueError(f"--param '{text}' must look like NAME=V1,V2,...")
    if name not in CONDITION_FIELDS:
        raise ValueError(f"--param: unknown parameter '{name}' (known: "
                         f"{', '.join(CONDITION_FIELDS)})")
    out = []
    for item in values.split(","):
        try:
            value = float(item)
        except ValueError:
            raise ValueError(f"--param {name}: '{item.strip()}' is not a number") from None
        ScenarioConfig.from_overrides(**{name: value})  # ValueError names field and range
        out.append(value)
    if len(set(out)) != len(out):
        raise ValueError(f"--param {name}: repeated value in '{values}'")
    return name, out


@dataclass(frozen=True)
class Point:
    policy: str  # a rule method ('slot-pid', 'slot-direct') or a run folder
    values: tuple[tuple[str, float], ...]

    @property
    def name(self) -> str:
        digest = hashlib.sha1(self.policy.encode()).hexdigest()[:8]
        label = Path(self.policy).name
        cond = "_".join(f"{k}={v:g}" for k, v in self.values)
        return f"{label}-{digest}__{cond}"


def points(policies: list[str], params: list[tuple[str, list[float]]]) -> list[Point]:
    names = [n for n, _ in params]
    if len(set(names)) != len(names):
        raise ValueError("--param: a parameter is given twice")
    combos = itertools.product(*[values for _, values in params])
    return [Point(p, tuple(zip(names, combo))) for combo in combos for p in policies]


def point_file(out: str, point: Point) -> Path:
    return Path(out) / "points" / f"{point.name}.json"


def run_point(point: Point, episodes: int, seed: int, out: str,
              scenario: dict[str, Any] | None = None) -> dict[str, Any]:
    import torch

    from hrl_mujoco.agent.policies import load_policy
    from hrl_mujoco.envs.lane_change import LaneChangeEnv
    from hrl_mujoco.studies.evaluation import evaluate

    torch.set_num_threads(1)
    done = point_file(out, point)
    if done.exists() and (kept := read_kept(done, "sweep point")) is not None:
        return kept
    label, policy, run = load_policy(point.policy,
                                     ScenarioConfig.from_overrides(**(scenario or {})))
    config = run.replace(**dict(point.values))
    metrics = evaluate(lambda: LaneChangeEnv(config=config), policy, episodes, seed,
                       progress=False, desc=point.name, detailed=True)
    recorded = {"noise_std": config.observation.noise_std, **config.overrides(),
                **dict(point.values)}
    result = {"policy": point.policy, "label": label, "values": dict(point.values),
              "scenario_overrides": recorded, "metrics": metrics}
    done.parent.mkdir(parents=True, exist_ok=True)
    write_json(done, result)
    return read_json(done, "sweep point", "delete it to recompute the point")


def write_outputs(results: list[dict[str, Any]], params: list[tuple[str, list[float]]],
                  out: Path, command: str, resumed: bool | None = None) -> list[str]:
    names = [n for n, _ in params]
    written = [str(write_text(out / "sweep.csv", sweep_report.sweep_csv(results, names))),
               str(write_text(out / "sweep.md",
                              sweep_report.sweep_markdown(results, names, command))),
               str(write_json(out / "sweep.json", {"command": command, "points": results,
                                                   "provenance": provenance(resumed=resumed)}))]
    for key, fig in sweep_report.heatmap_figures(results, params):
        written.append(save_figure(fig, out / f"heatmap_{key}.png"))
    return written


def run_sweep(out: str, policies: list[str], params: list[tuple[str, list[float]]],
              episodes: int, seed: int, scenario: dict[str, Any], runner: str, workers: int, address: str | None,
              progress: bool, command: str) -> dict[str, Any]:
    from hrl_mujoco.agent.policies import load_policy

    config = ScenarioConfig.from_overrides(**scenario)  # a bad field fails before any work
    labels = [load_policy(p, config)[0] for p in policies]  # ... and so does a bad policy
    if len(set(labels)) != len(labels):
        raise UserError(f"two policies share the label {labels}; give distinct run folders")
    pts = points(policies, params)
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"--out {folder} is a file, not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    units = [Unit(p.name, (p, episodes, seed, out, scenario), point_file(out, p)) for p in pts]
    kept = any(point_file(out, p).exists() for p in pts)
    start = time.perf_counter()
    try:
        results = run_units(units, run_point, runner, workers, address, progress, desc="sweep")
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
    written = write_outputs(results, params, folder, command, resumed=kept)
    return {"points": len(results), "wall_seconds": time.perf_counter() - start,
            "files": written}
