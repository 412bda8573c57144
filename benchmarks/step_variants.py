"""What each change to the scene's numerics would buy, and how far it moves the results: the
scene is built as usual, then one variant is written into its MjModel (collision filtering,
solver settings, integrator) or the config (timestep). For each variant: the env's and bare
mj_step's speed against the model as it is (interleaved rounds, medians of the per-round
ratios, in the thread's CPU time so that other processes on a shared machine do not enter
them), the largest relative change over the 40-episode slot-pid metrics (``evaluate``'s
JSON without its wall time) and over ``vehicle-check --quick``'s figures, and whether every
vehicle check still passes. Nothing here changes the default model. Measures and prints (not a
test); ``--json`` also writes the figures with the provenance record (command, code version,
libraries, machine and its load at the start and end, wall time).

    OMP_NUM_THREADS=1 python benchmarks/step_variants.py [--episodes 40] [--speed-episodes 4]
        [--rounds 3] [--vehicle default] [--only NAME,...] [--speed-only] [--json PATH]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import mujoco

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.config import ScenarioConfig
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.sim import physics as physics_module
from hrl_mujoco.studies import vehicle_check
from hrl_mujoco.studies.evaluation import evaluate_policy

Edit = Callable[[physics_module.ScenePhysics], None]


def _chassis_geoms(p: physics_module.ScenePhysics) -> list[int]:
    m = p.model
    return [int(m.geom("ego/chassis_body").id)] + [int(m.geom(f"{n}/chassis").id)
                                                   for n in p.traffic_names]


def pairs_only(p: physics_module.ScenePhysics) -> None:
    """No contact but the four tyre-ground pairs: every geom's contype and conaffinity 0
    (ego-car collisions would then be judged from the footprints alone)."""
    p.model.geom_contype[:] = 0
    p.model.geom_conaffinity[:] = 0


def traffic_apart(p: physics_module.ScenePhysics) -> None:
    """The traffic cars collide with the ego only, not with each other (bits: ego 2/4,
    traffic 4/2)."""
    m, geoms = p.model, _chassis_geoms(p)
    m.geom_contype[geoms[0]], m.geom_conaffinity[geoms[0]] = 2, 4
    for g in geoms[1:]:
        m.geom_contype[g], m.geom_conaffinity[g] = 4, 2


def _opt(**fields: Any) -> Edit:
    def edit(p: physics_module.ScenePhysics) -> None:
        for name, value in fields.items():
            setattr(p.model.opt, name, value)
    return edit


def _disable(flag: int) -> Edit:
    def edit(p: physics_module.ScenePhysics) -> None:
        p.model.opt.disableflags |= int(flag)
    return edit


S, I, D = mujoco.mjtSolver, mujoco.mjtIntegrator, mujoco.mjtDisableBit
# name: (model edit or None, config overrides, what it is)
VARIANTS: dict[str, tuple[Edit | None, dict[str, Any], str]] = {
    "as_is": (None, {}, ("the model as built: Newton, 50 iterations, tolerance 1e-8, "
                         "implicitfast, dt 5 ms")),
    "pairs_only": (pairs_only, {}, "only the tyre-ground pairs collide"),
    "traffic_apart": (traffic_apart, {}, "traffic cars collide with the ego only"),
    "tolerance_1e-6": (_opt(tolerance=1e-6), {}, "solver tolerance 1e-6"),
    "tolerance_1e-4": (_opt(tolerance=1e-4), {}, "solver tolerance 1e-4"),
    "iterations_1": (_opt(iterations=1, ls_iterations=10), {},
                     "one Newton iteration, 10 line-search iterations"),
    "cg": (_opt(solver=S.mjSOL_CG), {}, "conjugate gradient solver"),
    "pgs": (_opt(solver=S.mjSOL_PGS), {}, "projected Gauss-Seidel solver"),
    "euler": (_opt(integrator=I.mjINT_EULER), {}, "semi-implicit Euler"),
    "implicit": (_opt(integrator=I.mjINT_IMPLICIT), {}, "implicit (full Jacobian)"),
    "rk4": (_opt(integrator=I.mjINT_RK4), {}, "Runge-Kutta 4"),
    "no_warmstart": (_disable(D.mjDSBL_WARMSTART), {}, "solver warm start off"),
    "dt_10ms": (None, {"physics_dt": 0.01}, "timestep 10 ms (5 steps a control period)"),
}


@contextlib.contextmanager
def variant(edit: Edit | None, physics_dt: float | None) -> Iterator[None]:
    """Every ScenePhysics built inside gets the edit; vehicle-check's timestep follows."""
    original = physics_module.ScenePhysics.__init__
    substeps = vehicle_check.SUBSTEPS

    def init(self: Any, *args: Any, **kwargs: Any) -> None:
        if physics_dt is not None:
            args = (*args[:3], physics_dt, *args[4:])
        original(self, *args, **kwargs)
        if edit is not None:
            edit(self)
            mujoco.mj_forward(self.model, self.data)

    physics_module.ScenePhysics.__init__ = init  # type: ignore[method-assign]
    if physics_dt is not None:
        vehicle_check.SUBSTEPS = round(vehicle_check.CONTROL_PERIOD / physics_dt)
    try:
        yield
    finally:
        physics_module.ScenePhysics.__init__ = original  # type: ignore[method-assign]
        vehicle_check.SUBSTEPS = substeps


def numbers(value: Any, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a JSON-like value, by path."""
    out: dict[str, float] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            if "wall" not in k and "plots" not in k:
                out.update(numbers(v, f"{prefix}{k}."))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.update(numbers(v, f"{prefix}{i}."))
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        out[prefix.rstrip(".")] = float(value)
    return out


def largest_change(base: dict[str, float], other: dict[str, float]) -> tuple[float, str]:
    """The largest relative change |a - b| / max(|a|, 1e-9) over the shared keys."""
    worst, where = 0.0, ""
    for k, a in base.items():
        b = other.get(k, math.nan)
        if not (math.isfinite(a) and math.isfinite(b)):
            continue
        change = abs(b - a) / max(abs(a), 1e-9)
        if change > worst:
            worst, where = change, k
    return worst, where


def cpu_seconds(env: LaneChangeEnv, seeds: list[int]) -> tuple[float, float, float]:
    """(env CPU seconds, bare mj_step CPU seconds, simulated seconds): the slot policy's
    episodes, then per episode the same reset and as many bare physics steps as it lasted
    (ego braked, traffic at its start speed)."""
    start = time.thread_time()
    seconds = [e.sim_seconds for e in rollout(env, SlotPolicy(env.config), seeds)]
    env_cpu = time.thread_time() - start
    phys, raw = env.physics, 0.0
    for seed, duration in zip(seeds, seconds):
        env.reset(seed=seed)
        phys.chassis.update(0.0, 0.0, 1.0)
        nstep = round(duration / env.config.vehicle.physics_dt)
        start = time.thread_time()
        mujoco.mj_step(phys.model, phys.data, nstep=nstep)
        raw += time.thread_time() - start
    return env_cpu, raw, sum(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40, help="slot-pid episodes")
    parser.add_argument("--speed-episodes", type=int, default=4, help="per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--vehicle", default="default")
    parser.add_argument("--only", default=None, help="comma-separated variant names")
    parser.add_argument("--speed-only", action="store_true", help="no slot-pid metrics or "
                        "vehicle-check figures")
    parser.add_argument("--json", default=None, help="also write the figures here")
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    names = list(VARIANTS) if a.only is None else ["as_is", *a.only.split(",")]
    config = ScenarioConfig.from_overrides(vehicle=a.vehicle)
    envs: dict[str, LaneChangeEnv] = {}
    for name in names:
        edit, overrides, _ = VARIANTS[name]
        with variant(edit, overrides.get("physics_dt")):
            envs[name] = LaneChangeEnv(config=config.replace(**overrides))
    env_ratio: dict[str, list[float]] = {n: [] for n in names}
    raw_ratio: dict[str, list[float]] = {n: [] for n in names}
    loads = [os.getloadavg()[0]]
    for r in range(a.rounds):
        seeds = list(range(100 * r, 100 * r + a.speed_episodes))
        rates = {}
        for name in names:
            env = envs[name]
            env_cpu, raw, simulated = cpu_seconds(env, seeds)
            rates[name] = (simulated / env_cpu, simulated / raw)
        for name in names:
            env_ratio[name].append(rates[name][0] / rates["as_is"][0])
            raw_ratio[name].append(rates[name][1] / rates["as_is"][1])
        loads.append(os.getloadavg()[0])
    loads.append(os.getloadavg()[0])
    if a.speed_only:
        print(f"vehicle {a.vehicle}; {a.rounds} rounds of {a.speed_episodes} slot-pid episodes, "
              f"thread CPU time; {os.cpu_count()} cores, 1-minute load {min(loads):.1f} to "
              f"{max(loads):.1f}")
        print("| variant | env speed | bare mj_step speed | bare mj_step, per-round range |")
        print("| --- | --- | --- | --- |")
        for name in names:
            print(f"| {name} | {statistics.median(env_ratio[name]):.3f} | "
                  f"{statistics.median(raw_ratio[name]):.3f} | {min(raw_ratio[name]):.2f} to "
                  f"{max(raw_ratio[name]):.2f} |")
        if a.json:
            write_record(a, names, env_ratio, raw_ratio, loads, None)
        return
    results: dict[str, dict[str, Any]] = {}
    for name in names:
        edit, overrides, _ = VARIANTS[name]
        with variant(edit, overrides.get("physics_dt")):
            start = time.perf_counter()
            metrics = evaluate_policy("slot-pid", a.episodes, 0, config.replace(**overrides),
                                      progress=False)
            check = vehicle_check.run_vehicle_check(a.vehicle, None, quick=True)
            results[name] = {"metrics": metrics, "check": check,
                             "seconds": time.perf_counter() - start}
        loads.append(os.getloadavg()[0])
    base = results["as_is"]
    base_metrics = numbers({k: v for k, v in base["metrics"].items() if k != "scenario"})
    base_check = numbers({k: v for k, v in base["check"].items() if k != "checks"})
    print(f"vehicle {a.vehicle}; speed: {a.rounds} rounds of {a.speed_episodes} slot-pid "
          f"episodes; results: {a.episodes} slot-pid episodes and vehicle-check --quick; "
          f"{os.cpu_count()} cores, 1-minute load {min(loads):.1f} to {max(loads):.1f}")
    print("| variant | env speed | bare mj_step speed | slot-pid success | largest change, "
          "slot-pid metrics | largest change, vehicle-check figures | checks pass |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in names:
        res = results[name]
        metrics = numbers({k: v for k, v in res["metrics"].items() if k != "scenario"})
        check = numbers({k: v for k, v in res["check"].items() if k != "checks"})
        m_change, m_where = largest_change(base_metrics, metrics)
        c_change, c_where = largest_change(base_check, check)
        checks = res["check"]["checks"]
        newly = [k for k, ok in checks.items() if not ok and base["check"]["checks"].get(k)]
        print(f"| {name} | {statistics.median(env_ratio[name]):.3f} | "
              f"{statistics.median(raw_ratio[name]):.3f} | "
              f"{res['metrics']['success_rate']:.1f}% | {m_change:.2e} ({m_where or '-'}) | "
              f"{c_change:.2e} ({c_where or '-'}) | "
              f"{sum(checks.values())}/{len(checks)}"
              f"{' (now failing: ' + ', '.join(newly) + ')' if newly else ''} |")
    failing = sorted(k for k, ok in base["check"]["checks"].items() if not ok)
    print(f"\nchecks failing as the model is (quick mode): {', '.join(failing) or 'none'}")
    print()
    for name in names:
        print(f"- {name}: {VARIANTS[name][2]}")
    if a.json:
        write_record(a, names, env_ratio, raw_ratio, loads, results)


def write_record(a: argparse.Namespace, names: list[str], env_ratio: dict[str, list[float]],
                 raw_ratio: dict[str, list[float]], loads: list[float],
                 results: dict[str, dict[str, Any]] | None) -> None:
    """The figures of the run, per variant, with the provenance record, to ``a.json``."""
    variants: dict[str, dict[str, Any]] = {}
    for name in names:
        entry: dict[str, Any] = {
            "description": VARIANTS[name][2],
            "env_speed": statistics.median(env_ratio[name]),
            "raw_mj_step_speed": statistics.median(raw_ratio[name]),
            "env_speed_rounds": env_ratio[name], "raw_mj_step_speed_rounds": raw_ratio[name]}
        if results is not None:
            base, res = results["as_is"], results[name]
            m_change, m_where = largest_change(
                numbers({k: v for k, v in base["metrics"].items() if k != "scenario"}),
                numbers({k: v for k, v in res["metrics"].items() if k != "scenario"}))
            c_change, c_where = largest_change(
                numbers({k: v for k, v in base["check"].items() if k != "checks"}),
                numbers({k: v for k, v in res["check"].items() if k != "checks"}))
            checks = res["check"]["checks"]
            entry.update({
                "success_rate": res["metrics"]["success_rate"],
                "collision_rate": res["metrics"]["collision_rate"],
                "metrics_largest_change": m_change, "metrics_largest_change_at": m_where,
                "check_largest_change": c_change, "check_largest_change_at": c_where,
                "checks_passed": sum(checks.values()), "checks": len(checks),
                "checks_failing": sorted(k for k, ok in checks.items() if not ok),
                "step_steer": [{"speed_m_s": s["speed_m_s"], "t90_s": s["mujoco"]["t90_s"],
                                "single_track_t90_s": s["single_track"]["t90_s"],
                                "t90_ratio": s["t90_ratio"], "checks": s["checks"]}
                               for s in res["check"]["step_steer"]],
                "seconds": res["seconds"]})
        variants[name] = entry
    record = {"vehicle": a.vehicle, "rounds": a.rounds, "speed_episodes": a.speed_episodes,
              "episodes": None if results is None else a.episodes,
              "speed_clock": "thread CPU time",
              "load_average_1min": {"min": min(loads), "max": max(loads)},
              "variants": variants, "provenance": provenance()}
    Path(a.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
