"""Where the time of the env goes: MuJoCo's own timers inside ``mj_step`` (microseconds per
physics step, per stage), and the env's control period split into its parts (microseconds per
control period). The env is driven by the slot policy over seeded episodes, on the default
car and on a vehicle file (by default results/vehicle/coulomb_no_assists.json: the Coulomb tyre without
assists). Measures and prints (not a test).

    OMP_NUM_THREADS=1 python benchmarks/step_profile.py [--episodes 6] [--vehicle V ...]

MuJoCo times its stages only with a timer callback installed (``mujoco.set_mjcb_time``). A
Python callable costs about 1 us a call (more than some stages), so the script compiles a
five-line C clock with the system's C compiler when there is one and hands MuJoCo its address;
without a compiler it falls back to Python's clock and says so. The callback is removed for the
control-period table, which wraps the env's parts in Python timers instead (the wrappers' own
cost, measured on an empty call, is taken off every part). ``--json`` also writes both tables
with the provenance record (command, code version, libraries, machine and its load at the start
and end, wall time).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco

from hrl_mujoco.agent.policies import SlotPolicy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.lane_change import LaneChangeEnv

T = mujoco.mjtTimer
STAGES = (  # (label, timer, indent)
    ("mj_step", T.mjTIMER_STEP, 0),
    ("forward", T.mjTIMER_FORWARD, 1),
    ("position", T.mjTIMER_POSITION, 2),
    ("kinematics", T.mjTIMER_POS_KINEMATICS, 3),
    ("inertia", T.mjTIMER_POS_INERTIA, 3),
    ("collision", T.mjTIMER_POS_COLLISION, 3),
    ("broad phase", T.mjTIMER_COL_BROAD, 4),
    ("narrow phase", T.mjTIMER_COL_NARROW, 4),
    ("make constraints", T.mjTIMER_POS_MAKE, 3),
    ("project", T.mjTIMER_POS_PROJECT, 3),
    ("velocity", T.mjTIMER_VELOCITY, 2),
    ("actuation", T.mjTIMER_ACTUATION, 2),
    ("constraint solver", T.mjTIMER_CONSTRAINT, 2),
    ("advance (integrator)", T.mjTIMER_ADVANCE, 1),
)
C_CLOCK = ("#include <time.h>\n"
           "double hrl_clock_us(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t);"
           " return t.tv_sec * 1e6 + t.tv_nsec * 1e-3; }\n")
_keep: list[Any] = []  # the clock MuJoCo calls must outlive the run


def install_clock() -> str:
    """Installs MuJoCo's timer callback; returns which clock it is."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler:
        folder = Path(tempfile.mkdtemp())
        (folder / "clock.c").write_text(C_CLOCK)
        library = folder / "libclock.so"
        done = subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", str(library),
                               str(folder / "clock.c")], capture_output=True, check=False)
        if done.returncode == 0:
            lib = ctypes.CDLL(str(library))
            lib.hrl_clock_us.restype = ctypes.c_double
            _keep.append(lib)
            mujoco.set_mjcb_time(lib.hrl_clock_us)
            return "C clock_gettime"

    def clock_us() -> float:
        return time.perf_counter() * 1e6

    _keep.append(clock_us)
    mujoco.set_mjcb_time(clock_us)
    return "Python perf_counter (about 1 us a call more per stage)"


def episodes(env: LaneChangeEnv, seeds: list[int],
             after: Callable[[], None] | None = None) -> int:
    """Runs the slot policy over the seeds; ``after()`` at the end of each episode. Returns
    the number of env steps."""
    policy, steps = SlotPolicy(env.config), 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            done = terminated or truncated
            steps += 1
        if after is not None:
            after()
    return steps


def step_table(env: LaneChangeEnv, seeds: list[int]) -> dict[str, Any]:
    """Microseconds per physics step by stage (MuJoCo's timers summed over the episodes), and
    what the solver saw: contacts, constraint rows, iterations, the final residual."""
    d = env.physics.data
    totals = {label: 0.0 for label, _, _ in STAGES}
    stats = {"steps": 0}

    def collect() -> None:
        for label, timer, _ in STAGES:
            totals[label] += float(d.timer[timer].duration)
        stats["steps"] += int(d.timer[T.mjTIMER_STEP].number)

    episodes(env, seeds, collect)
    n = max(stats["steps"], 1)
    return {"us": {k: v / n for k, v in totals.items()}, "steps": stats["steps"]}


def solver_figures(env: LaneChangeEnv, seeds: list[int]) -> dict[str, float]:
    """Per physics step, sampled once per control period: contacts, constraint rows, solver
    iterations, and the solver's last improvement and gradient norm."""
    d, m = env.physics.data, env.physics.model
    rows: list[tuple[float, ...]] = []
    env.control_callback = lambda _env: rows.append((
        d.ncon, d.nefc, d.solver_niter[0],
        float(d.solver[max(int(d.solver_niter[0]) - 1, 0)].improvement),
        float(d.solver[max(int(d.solver_niter[0]) - 1, 0)].gradient)))
    episodes(env, seeds)
    env.control_callback = None
    k = max(len(rows), 1)
    return {"nbody": m.nbody, "nv": m.nv, "ngeom": m.ngeom, "npair": m.npair,
            "ncon": sum(r[0] for r in rows) / k, "nefc": sum(r[1] for r in rows) / k,
            "iterations": sum(r[2] for r in rows) / k,
            "max_iterations": max(r[2] for r in rows),
            "last_improvement_max": max(r[3] for r in rows),
            "last_gradient_max": max(r[4] for r in rows),
            "opt_iterations": m.opt.iterations, "opt_tolerance": m.opt.tolerance}


class _Timed:
    """A callable's wrapper that adds its wall time to ``totals[label]``."""

    def __init__(self, fn: Callable, label: str, totals: dict[str, float],
                 counts: dict[str, int]):
        self.fn, self.label, self.totals, self.counts = fn, label, totals, counts

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        out = self.fn(*args, **kwargs)
        self.totals[self.label] += time.perf_counter() - start
        self.counts[self.label] += 1
        return out


class _Proxy:
    """An object whose call is timed and whose attributes are the wrapped object's."""

    def __init__(self, obj: Any, timed: _Timed):
        object.__setattr__(self, "_obj", obj)
        object.__setattr__(self, "_timed", timed)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._timed(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._obj, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._obj, name, value)


def wrapper_cost(reps: int = 20000) -> float:
    """Seconds one _Timed call adds around an empty function."""
    totals, counts = {"x": 0.0}, {"x": 0}
    timed = _Timed(lambda: None, "x", totals, counts)
    start = time.perf_counter()
    for _ in range(reps):
        timed()
    wrapped = time.perf_counter() - start
    start = time.perf_counter()
    def f() -> None:
        return None

    for _ in range(reps):
        f()
    bare = time.perf_counter() - start
    return max(wrapped - bare, 0.0) / reps


PARTS = ("env.step", "physics.step", "chassis update", "tyre/assist per step", "mj_step",
         "state read (ego)", "traffic", "controller", "events", "observation", "policy")


def period_table(env: LaneChangeEnv, seeds: list[int]) -> dict[str, Any]:
    """Microseconds per control period of each part of the env, the slot policy included."""
    totals = {p: 0.0 for p in PARTS}
    counts = {p: 0 for p in PARTS}
    phys, task, chassis = env.physics, env.task, env.physics.chassis

    def wrap(obj: Any, name: str, label: str) -> None:
        setattr(obj, name, _Timed(getattr(obj, name), label, totals, counts))

    wrap(chassis, "update", "chassis update")
    wrap(chassis, "step_update", "tyre/assist per step")
    wrap(phys, "step", "physics.step")
    wrap(phys, "ego", "state read (ego)")
    wrap(task, "before_control_period", "traffic")
    wrap(task, "control_period_events", "events")
    env.controller = _Proxy(env.controller, _Timed(env.controller, "controller", totals, counts))
    env.observation = _Proxy(env.observation,
                             _Timed(env.observation, "observation", totals, counts))
    policy = SlotPolicy(env.config)
    timed_policy = _Timed(policy, "policy", totals, counts)
    timed_step = _Timed(env.step, "env.step", totals, counts)
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = timed_step(timed_policy(obs))
            done = terminated or truncated
    overhead = wrapper_cost()
    periods = counts["physics.step"]
    # Take each wrapper's own cost off its part, and the inner wrappers' off the outer parts.
    net = {p: totals[p] - counts[p] * overhead for p in PARTS}
    inner_step = counts["chassis update"] + counts["tyre/assist per step"]
    net["physics.step"] -= inner_step * overhead
    net["mj_step"] = net["physics.step"] - net["chassis update"] - net["tyre/assist per step"]
    inside_env = sum(counts[p] for p in ("physics.step", "state read (ego)", "traffic",
                                         "events", "controller", "observation")) + inner_step
    net["env.step"] -= inside_env * overhead
    listed = sum(net[p] for p in ("physics.step", "state read (ego)", "traffic", "events",
                                  "controller", "observation"))
    net["rest of env.step"] = net["env.step"] - listed
    us = {p: 1e6 * v / max(periods, 1) for p, v in net.items()}
    return {"us": us, "periods": periods, "wrapper_us": 1e6 * overhead,
            "per_step_updates": counts["tyre/assist per step"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--vehicle", nargs="*",
                        default=["default", "results/vehicle/coulomb_no_assists.json"])
    parser.add_argument("--json", default=None, help="also write the figures here")
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    seeds = list(range(a.episodes))
    envs = {v: LaneChangeEnv(vehicle=v) for v in a.vehicle}
    clock = install_clock()
    steps = {v: step_table(env, seeds) for v, env in envs.items()}
    mujoco.set_mjcb_time(None)
    solver = {v: solver_figures(env, seeds) for v, env in envs.items()}
    periods = {v: period_table(LaneChangeEnv(vehicle=v), seeds) for v in a.vehicle}
    names = [Path(v).stem for v in a.vehicle]
    print(f"mj_step by stage, us per physics step ({a.episodes} slot-pid episodes; "
          f"timer clock: {clock})")
    print(f"| stage | {' | '.join(names)} |")
    print("| --- |" + " --- |" * len(names))
    for label, _, indent in STAGES:
        cells = " | ".join(f"{steps[v]['us'][label]:.1f}" for v in a.vehicle)
        print(f"| {'&nbsp;' * 2 * indent}{label} | {cells} |")
    for key in ("nbody", "nv", "ngeom", "npair", "ncon", "nefc", "iterations", "max_iterations",
                "last_improvement_max", "last_gradient_max", "opt_iterations", "opt_tolerance"):
        cells = " | ".join(f"{solver[v][key]:.3g}" for v in a.vehicle)
        print(f"| {key} | {cells} |")
    print()
    print("control period by part, us per control period (wrappers' own cost "
          f"{periods[a.vehicle[0]]['wrapper_us']:.2f} us a call taken off)")
    print(f"| part | {' | '.join(names)} |")
    print("| --- |" + " --- |" * len(names))
    for label in ("env.step", "physics.step", "chassis update", "tyre/assist per step",
                  "mj_step", "state read (ego)", "traffic", "controller", "events",
                  "observation", "rest of env.step", "policy"):
        cells = " | ".join(f"{periods[v]['us'][label]:.1f}" for v in a.vehicle)
        print(f"| {label} | {cells} |")
    cells = " | ".join(f"{periods[v]['per_step_updates'] / max(periods[v]['periods'], 1):.2f}"
                       for v in a.vehicle)
    print(f"| per-step updates per period | {cells} |")
    if a.json:
        record = {"episodes": a.episodes, "timer_clock": clock,
                  "vehicles": {v: {"stage_us_per_physics_step": steps[v]["us"],
                                   "physics_steps": steps[v]["steps"],
                                   "solver": {k: float(x) for k, x in solver[v].items()},
                                   "part_us_per_control_period": periods[v]["us"],
                                   "control_periods": periods[v]["periods"],
                                   "per_step_updates": periods[v]["per_step_updates"],
                                   "wrapper_us": periods[v]["wrapper_us"]}
                               for v in a.vehicle},
                  "provenance": provenance()}
        Path(a.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
