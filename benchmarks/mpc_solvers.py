"""Which solver for the MPC's QPs: OSQP as the MPC uses it (set up once, updated, warm
started), OSQP cold, Clarabel cold and updated, and python-control's own MPC
(``control.optimal.create_mpc_iosystem``, scipy's SLSQP), timed on the same problems.

The QPs are those of a closed loop: the MPC (default weights, limits and horizon of
hrl_mujoco/config.py, the committed gains file's identified plants) tracking the sharp lane
change (10 m at 13 km/h) and the lane after it on the identified plants (integrated finely, as
tests/test_mpc.py does). Every lateral and longitudinal QP of that run is kept and solved again
by each solver; the objectives are compared so that all solve the same problem. Times are the
thread's CPU time (the machine is shared), one core.

    pip install -e ".[bench]"   # Clarabel
    python benchmarks/mpc_solvers.py [--json results/mpc/solvers.json]
"""

from __future__ import annotations

import argparse
import json
import time

import control as ct
import numpy as np
from scipy import sparse

from hrl_mujoco.actions import MPCControl
from hrl_mujoco.config import ScenarioConfig
from hrl_mujoco.controllers.gains import load_gains
from hrl_mujoco.controllers.mpc import HorizonQP, IdentifiedCar
from hrl_mujoco.controllers.tracking import LanePath

SECONDS = 8.0  # s of closed loop: the change, then lane following
IOSYSTEM_CALLS = 3  # python-control's MPC is slow: a few calls say enough


def closed_loop(cfg: ScenarioConfig) -> tuple[MPCControl, dict[str, list]]:
    """The MPC around the identified plants; every QP kept, and each solve's CPU time."""
    control = MPCControl(cfg, load_gains())
    tracker = control.tracker
    kept: dict[str, list] = {"lateral": [], "longitudinal": []}
    solve = HorizonQP.solve

    def keep(qp: HorizonQP, *args, **kwargs):
        start = time.thread_time()
        result = solve(qp, *args, **kwargs)
        seconds = time.thread_time() - start
        kept["longitudinal" if qp is tracker.mpc.longitudinal else "lateral"].append(
            (qp.problem(), qp.objective, 1e3 * seconds))
        return result

    HorizonQP.solve = keep  # type: ignore[method-assign]
    try:
        speed = 13.0 / 3.6
        tracker.reset(speed)
        tracker.set_target(LanePath(5.0, 0.0, 15.0, cfg.lane_width), speed)
        car = IdentifiedCar(tracker.speed_model, tracker.mpc.steering, speed=speed)
        for _ in range(round(SECONDS / cfg.control_period)):
            car.step(*tracker(car.x, car.y, car.yaw, car.speed), cfg.control_period)
    finally:
        HorizonQP.solve = solve  # type: ignore[method-assign]
    return control, kept


def as_used(cfg: ScenarioConfig) -> list[float]:
    """CPU ms of each whole MPC solve (reference, updates, both QPs) in the same closed loop,
    as the env runs it (OSQP set up once, updated, warm started)."""
    closed_loop(cfg)  # warm-up of imports and caches
    control, _ = closed_loop(cfg)
    return [1e3 * t for t in control.tracker.solve_cpu_seconds]


def osqp_cold(problem) -> tuple[float, float]:
    import osqp

    from hrl_mujoco.controllers.mpc import OSQP_SETTINGS

    P, q, A, lower, upper = problem
    start = time.thread_time()
    solver = osqp.OSQP()
    solver.setup(P, q, A, lower, upper, **{**OSQP_SETTINGS, "warm_starting": False})
    result = solver.solve(raise_error=False)
    return 1e3 * (time.thread_time() - start), float(result.info.obj_val)


def clarabel_form(problem):
    """(P, q, A, b, cones) for Clarabel: l <= Az <= u as equality rows (l = u) in a zero cone
    and the rest as two one-sided rows in the nonnegative cone."""
    import clarabel as cl

    P, q, A, lower, upper = problem
    eq = lower == upper
    A = A.tocsr()
    a_cl = sparse.vstack([A[eq], A[~eq], -A[~eq]]).tocsc()
    b = np.concatenate([upper[eq], upper[~eq], -lower[~eq]])
    return P, q, a_cl, b, [cl.ZeroConeT(int(eq.sum())), cl.NonnegativeConeT(int(2 * (~eq).sum()))]


def clarabel_settings():
    import clarabel as cl

    settings = cl.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False  # data updates need the problem's shape kept
    return settings


def clarabel(problem) -> tuple[float, float]:
    """Clarabel (interior point, no warm start) set up and solved from scratch."""
    import clarabel as cl

    P, q, A, b, cones = clarabel_form(problem)
    start = time.thread_time()
    solution = cl.DefaultSolver(P, q, A, b, cones, clarabel_settings()).solve()
    return 1e3 * (time.thread_time() - start), float(solution.obj_val)


def clarabel_updated(problems) -> list[float]:
    """Clarabel set up once, then each problem's values written in (``update``) and solved:
    the way the MPC uses OSQP."""
    import clarabel as cl

    P, q, A, b, cones = clarabel_form(problems[0])
    solver = cl.DefaultSolver(P, q, A, b, cones, clarabel_settings())
    times = []
    for problem in problems:
        P, q, A, b, _ = clarabel_form(problem)
        start = time.thread_time()
        solver.update(P=P.data, q=q, A=A.data, b=b)
        solver.solve()
        times.append(1e3 * (time.thread_time() - start))
    return times


def iosystem(cfg: ScenarioConfig, control: MPCControl) -> dict[str, float]:
    """python-control's MPC on the lateral model at the lane change's speed (time-invariant:
    its optimiser takes one model), with the same horizon, cost, bounds and terminal cost."""
    mpc = control.tracker.mpc
    speed, dt, n = 13.0 / 3.6, mpc.dt, mpc.steps
    zero = np.zeros(1)
    A, B, _ = mpc.lateral_matrices(np.array([speed]), zero, zero)
    system = ct.ss(A[0], B[0], np.eye(4), np.zeros((4, 1)), dt=dt)
    lim = mpc.limits
    constraints = [ct.optimal.input_range_constraint(system, [-lim.steer_rate * dt],
                                                     [lim.steer_rate * dt]),
                   ct.optimal.state_range_constraint(system, [-np.inf] * 3 + [-lim.steer],
                                                     [np.inf] * 3 + [lim.steer])]
    cost = ct.optimal.quadratic_cost(system, mpc.lateral_Q, mpc.lateral_R)
    terminal = ct.optimal.quadratic_cost(system, mpc.lateral_terminal_cost(speed), None)
    start = time.thread_time()
    ctrl = ct.optimal.create_mpc_iosystem(system, np.arange(n) * dt, cost, constraints,
                                          terminal_cost=terminal)
    build = time.thread_time() - start
    x0 = np.array([0.3, 0.05, 0.0, 0.0])
    times, guess = [], np.zeros(ctrl.nstates)
    for _ in range(IOSYSTEM_CALLS):
        start = time.thread_time()
        move = ctrl.output(0.0, guess, x0)
        times.append(1e3 * (time.thread_time() - start))
    # The same first move from our QP, for comparison.
    qp = mpc.lateral
    qp.reset()
    _, _, U = qp.solve(x0, np.zeros((n, 4)), np.zeros((n, 4)), np.repeat(A, n, axis=0),
                       np.repeat(B, n, axis=0), mpc.lateral_terminal_cost(speed))
    return {"create_mpc_iosystem_build_ms": 1e3 * build,
            "create_mpc_iosystem_solve_ms_median": float(np.median(times)),
            "create_mpc_iosystem_solve_ms_max": float(max(times)),
            "create_mpc_iosystem_first_move": float(np.ravel(move)[0]),
            "osqp_first_move_same_problem": float(U[0, 0])}


def summary(name: str, values: list[float]) -> dict[str, float]:
    p50, p99 = np.percentile(values, [50, 99])
    return {f"{name}_p50": float(p50), f"{name}_p99": float(p99), f"{name}_max": max(values)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the figures here")
    args = parser.parse_args()
    cfg = ScenarioConfig(controller="mpc")
    out: dict[str, float | int | str] = {"solver_time": "thread CPU time, one core"}
    out.update(summary("mpc_solve_as_used_ms", as_used(cfg)))
    control, kept = closed_loop(cfg)
    for kind, problems in kept.items():
        out.update(summary(f"{kind}_osqp_as_used_ms", [ms for *_, ms in problems]))
        cold, cla, gap = [], [], []
        for problem, objective, _ in problems:  # objective: OSQP's, as the MPC solved it
            t_osqp, obj_osqp = osqp_cold(problem)
            t_cla, obj_cla = clarabel(problem)
            cold.append(t_osqp)
            cla.append(t_cla)
            gap.append(max(abs(obj_cla - objective), abs(obj_osqp - objective))
                       / max(1.0, abs(objective)))
        out[f"{kind}_qps"] = len(problems)
        out.update(summary(f"{kind}_clarabel_updated_ms",
                           clarabel_updated([problem for problem, *_ in problems])))
        out.update(summary(f"{kind}_osqp_cold_ms", cold))
        out.update(summary(f"{kind}_clarabel_ms", cla))
        out[f"{kind}_objective_max_rel_gap"] = max(gap)  # the solvers agree
    out.update(iosystem(cfg, control))
    print(json.dumps(out, indent=2))
    if args.json:
        with open(args.json, "w") as f:
            f.write(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
