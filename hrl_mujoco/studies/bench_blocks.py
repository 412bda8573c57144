"""benchmarks/README.md's figures of the lane-change env: ``hrl-mujoco bench``
(hrl_mujoco/studies/bench.py) and the benchmarks/ scripts' files (training, tyres and assists,
the step profile, the numerics variants, the vector env, start-up), each target judged and
each file's maker named.
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

from hrl_mujoco.eval.doc_blocks import markdown_table, number, span
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, meets, wrap

BENCH = "benchmarks/results/bench.json"
TRAIN_BENCH = "benchmarks/results/train_bench_hddqn-pid-lstm_seed0.json"
TYRE_ASSIST = "benchmarks/results/tyre_assist_cost.json"
STEP_PROFILE = "benchmarks/results/step_profile.json"
# The benchmarks' targets: (figure, at least / at most, bound).
SPEED_TARGETS = {"realtime_factor": 300.0, "env_over_raw": 0.75, "env_over_highway_env": 4.0}
RENDER_FPS_TARGET = 20.0
TRAIN_TARGETS = {"train_wall_seconds": ("at most", 600.0), "success_rate": ("at least", 98.0),
                 "collision_rate": ("at most", 2.0), "lane_invasion_rate": ("at most", 0.0)}


def bench_speed(src: Sources) -> str:
    """benchmarks/README.md: `hrl-mujoco bench`'s real-time figures, each target judged."""
    b = src.json(BENCH)
    on, off = (b[f"tyres_assists_{k}_realtime_factor"] for k in ("on", "off"))
    rows = [
        ["env with the slot policy (`realtime_factor`)", f"{b['realtime_factor']:.0f}x",
         f"at least {SPEED_TARGETS['realtime_factor']:g}x",
         meets(b["realtime_factor"], SPEED_TARGETS["realtime_factor"])],
        ["the same model stepped bare (`raw_mj_step_realtime_factor`)",
         f"{b['raw_mj_step_realtime_factor']:.0f}x", "", ""],
        ["env over bare `mj_step` (`env_over_raw`)", f"{b['env_over_raw']:.2f}",
         f"at least {SPEED_TARGETS['env_over_raw']:g}",
         meets(b["env_over_raw"], SPEED_TARGETS["env_over_raw"])],
        [" ".join(filter(None, ("highway-env", b.get("highway_env_version"),
                                "(`highway_env_realtime_factor`)"))),
         f"{number(b['highway_env_realtime_factor'], 0)}x", "", ""],
        ["env over highway-env (`env_over_highway_env`)",
         f"{number(b['env_over_highway_env'], 2)}x",
         f"at least {SPEED_TARGETS['env_over_highway_env']:g}x",
         meets(b["env_over_highway_env"], SPEED_TARGETS["env_over_highway_env"])],
        ["CommonRoad single-track / kinematic env over the MuJoCo env",
         f"{b['single_track_over_mujoco']:.2f}x / {b['kinematic_over_mujoco']:.2f}x", "", ""],
        ["env with the MPC tracker (`mpc_realtime_factor`), over the PID env",
         f"{number(b['mpc_realtime_factor'], 0)}x, {number(b['mpc_over_pid'], 2)}", "", ""],
        ["MPC solve time, thread CPU p50 / p99 / largest",
         (f"{number(b['mpc_solve_cpu_ms_p50'], 2)} / {number(b['mpc_solve_cpu_ms_p99'], 2)} / "
          f"{number(b['mpc_solve_cpu_ms_max'], 2)} ms ({b['mpc_solves']} solves, "
          f"{b['mpc_fallbacks']} fallbacks)"), "", ""],
        [("peak tyre with ABS, traction and stability control over the Coulomb tyre without "
          "them (`tyres_assists_on_over_off`)"),
         (f"{b['tyres_assists_on_over_off']:.2f} ({on:.0f}x against {off:.0f}x; "
          f"{b['tyres_assists_cost_us_per_control_period']:+.0f} us a control period)"),
         "", ""],
    ]
    return (markdown_table(["figure", "value", "target", "target met"], rows) + "\n\n"
            + wrap(f"{b['episodes']} episodes in {b['rounds']} rounds, "
                   f"{b['simulated_seconds']:.0f} simulated seconds of the env. ")
            + "\n" + made_by(src, BENCH))


def bench_render(src: Sources) -> str:
    """benchmarks/README.md: `hrl-mujoco bench --render`'s frame rates against the target."""
    b = src.json(BENCH)
    rows = [[f"renderer alone (`render_fps`), {b['render_size']}", f"{b['render_fps']:.0f} fps",
             f"at least {RENDER_FPS_TARGET:g} fps", meets(b["render_fps"], RENDER_FPS_TARGET)],
            ["a frame every control period of a running episode (`render_fps_with_physics`)",
             f"{b['render_fps_with_physics']:.0f} fps", f"at least {RENDER_FPS_TARGET:g} fps",
             meets(b["render_fps_with_physics"], RENDER_FPS_TARGET)]]
    return (markdown_table(["figure", "value", "target", "target met"], rows) + "\n\n"
            + made_by(src, BENCH))


def train_bench(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/train_bench.py's run, each target judged."""
    r = src.json(TRAIN_BENCH)
    e = r["eval"]

    def judged(key: str, value: float, unit: str) -> list[str]:
        how, bound = TRAIN_TARGETS[key]
        return [f"{how} {bound:g}{unit}", meets(value, bound, how == "at least")]

    rows = [[f"training wall time, {r['episodes']} episodes", f"{r['train_wall_seconds']:.0f} s",
             *judged("train_wall_seconds", r["train_wall_seconds"], " s")],
            ["of it network updates", f"{r['update_wall_seconds']:.0f} s ({r['updates']} updates)",
             "", ""],
            [(f"evaluation success, {e['episodes']} episodes (seeds {e['seed']}-"
              f"{e['seed'] + e['episodes'] - 1})"), f"{e['success_rate']:.1f}%",
             *judged("success_rate", e["success_rate"], "%")],
            ["evaluation collision", f"{e['collision_rate']:.1f}%",
             *judged("collision_rate", e["collision_rate"], "%")],
            ["evaluation lane invasion", f"{e['lane_invasion_rate']:.1f}%",
             *judged("lane_invasion_rate", e["lane_invasion_rate"], "%")],
            ["first episode where the running success (100 learning episodes) reached 90%",
             str(r["first_episode_running_success_90"]), "", ""],
            ["running success of the last 100 learning episodes (exploration on)",
             f"{r['final_running_success_rate']:.0f}%", "", ""],
            ["evaluation wall time", f"{r['eval_wall_seconds']:.0f} s", "", ""],
            ["peak RSS", f"{r['peak_rss_mib']:.0f} MiB", "", ""]]
    noise = "no observation noise" if not r["noise_std"] else f"noise {r['noise_std']:g}"
    return (markdown_table(["figure", "value", "target", "target met"], rows) + "\n\n"
            + wrap(f"{r['method']}, training seed {r['seed']}, {noise}.") + "\n"
            + made_by(src, TRAIN_BENCH))


TYRE_VARIANT_NAMES = {
    "as_is": "Coulomb tyre, no traction or stability control",
    "peak": "peak tyre",
    "peak_tc_sc": "peak tyre, traction and stability control",
    "as_is_patch": "Coulomb, no assists, ice patch (x 20-40 m, mu 0.2)",
    "peak_tc_sc_patch": "peak tyre and assists, ice patch",
}


def tyre_assist_cost(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/tyre_assist_cost.py's cost per control period."""
    r = src.json(TYRE_ASSIST)
    m = r["medians"]
    rows = [[TYRE_VARIANT_NAMES.get(k, k), f"{v['us_per_control_period']:.0f}",
             f"{v['cpu_us_per_control_period']:.0f}", f"{v['realtime_factor']:.0f}x",
             f"{v['realtime_factor_over_as_is']:.3f}"] for k, v in m.items()]
    return (markdown_table(["car", "us per control period, wall",
                            "us per control period, thread CPU", "real-time factor",
                            "real-time factor over the first row's, same round"], rows)
            + "\n\n" + wrap(f"{r['episodes_per_round']} episodes a variant in each of "
                            f"{r['rounds']} rounds; medians over the rounds.")
            + "\n" + made_by(src, TYRE_ASSIST))


STAGE_ROWS = (("mj_step", 0), ("forward", 1), ("position", 2), ("kinematics", 3),
              ("inertia", 3), ("collision", 3), ("broad phase", 4), ("narrow phase", 4),
              ("make constraints", 3), ("velocity", 2), ("actuation", 2),
              ("constraint solver", 2), ("advance (integrator)", 1))
PART_ROWS = (("env.step", "env.step, all"), ("mj_step", "mj_step (10 steps)"),
             ("chassis update", "chassis update (tyres, brakes, assists; sim/chassis.py)"),
             ("tyre/assist per step", "tyre and assist updates before single steps"),
             ("state read (ego)", "state read (`physics.ego`)"),
             ("traffic", "traffic (`task.before_control_period`)"),
             ("controller", "controller (PID tracking)"),
             ("events", "events (`task.control_period_events`)"),
             ("observation", "observation (once a decision)"),
             ("rest of env.step", "the rest of env.step"), ("policy", "slot policy"))


def step_profile(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/step_profile.py's stage and control-period tables."""
    r = src.json(STEP_PROFILE)
    vehicles = r["vehicles"]
    names = [Path(v).stem for v in vehicles]
    stages = [["&nbsp;" * 2 * indent + label,
               *(f"{v['stage_us_per_physics_step'][label]:.1f}" for v in vehicles.values())]
              for label, indent in STAGE_ROWS]

    def part(v: dict[str, Any], key: str) -> str:
        us = v["part_us_per_control_period"]
        share = f" ({100 * us[key] / us['env.step']:.0f}%)" if key != "env.step" else ""
        return f"{us[key]:.1f}{share}"

    parts = [[label, *(part(v, key) for v in vehicles.values())] for key, label in PART_ROWS]
    parts.append(["updates before single steps, per control period",
                  *(f"{v['per_step_updates'] / max(v['control_periods'], 1):.2f}"
                    for v in vehicles.values())])
    solver = "; ".join(
        f"{n}: {s['nbody']:.0f} bodies, {s['nv']:.0f} dof, {s['ngeom']:.0f} geoms, "
        f"{s['ncon']:.1f} contacts and {s['nefc']:.1f} constraint rows a sampled step, "
        f"{s['iterations']:.2f} solver iterations on average ({s['max_iterations']:.0f} at most)"
        for n, s in zip(names, (v["solver"] for v in vehicles.values())))
    return (markdown_table(["stage (us per physics step)", *names], stages) + "\n\n"
            + markdown_table(["part (us per control period, share of env.step)", *names], parts)
            + "\n\n" + wrap(f"{r['episodes']} slot-pid episodes per vehicle; MuJoCo's timers "
                            f"with the {r['timer_clock']} clock. {solver}.")
            + "\n" + made_by(src, STEP_PROFILE))


STEP_VARIANTS = "benchmarks/results/step_variants.json"
STEP_VARIANT_NAMES = {
    "as_is": "as is",
    "pairs_only": "pairs only (no geom collides but the tyre pairs)",
    "traffic_apart": "traffic collides with the ego only",
    "tolerance_1e-6": "tolerance 1e-6",
    "tolerance_1e-4": "tolerance 1e-4",
    "iterations_1": "1 Newton iteration, 10 line search",
    "cg": "CG solver",
    "pgs": "PGS solver",
    "euler": "Euler",
    "implicit": "implicit",
    "rk4": "RK4",
    "no_warmstart": "no warm start",
    "dt_10ms": "dt 10 ms (5 steps a period)",
}


def _change(value: float, where: str) -> str:
    return "0" if value == 0 else f"{value:.1e}" + (f" (`{where}`)" if where else "")


def step_variants(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/step_variants.py's speed and result change of each
    variant of the scene's numerics against the model as it is."""
    r = src.json(STEP_VARIANTS)
    v = r["variants"]
    base_failing = set(v["as_is"].get("checks_failing", []))
    results = r["episodes"] is not None
    rows = []
    for name, f in v.items():
        row = [STEP_VARIANT_NAMES.get(name, name), f"{f['env_speed']:.3f}",
               f"{f['raw_mj_step_speed']:.3f} ({span(f['raw_mj_step_speed_rounds'], 2)})"]
        if results:
            newly = [k for k in f["checks_failing"] if k not in base_failing]
            row += [f"{f['success_rate']:.0f}%",
                    _change(f["metrics_largest_change"], f["metrics_largest_change_at"]),
                    _change(f["check_largest_change"], f["check_largest_change_at"]),
                    f"{f['checks_passed']}/{f['checks']}"
                    + (f" (fails: {', '.join(f'`{k}`' for k in newly)})" if newly else "")]
        rows.append(row)
    head = ["variant", "env speed", "bare mj_step speed (per-round range)"]
    if results:
        head += ["slot-pid success", "largest change, slot-pid metrics",
                 "largest change, vehicle-check figures", "quick checks pass"]
    runs = (f"Speed: {r['rounds']} interleaved rounds of {r['speed_episodes']} slot-pid "
            f"episodes a variant, {r['speed_clock']}, medians of the per-round ratios to as is.")
    if results:
        failing = sorted(base_failing)
        runs += (f" Results: {r['episodes']} slot-pid episodes and `vehicle-check --quick` "
                 f"per variant; quick checks failing as the model is: "
                 + (", ".join(f"`{k}`" for k in failing) if failing else "none") + ".")
        steer = [(label, s) for n, label in (("as_is", "as is"), ("dt_10ms", "dt 10 ms"))
                 if n in v for s in v[n]["step_steer"]]
        if steer:
            runs += " Step steer yaw-rate rise time t90 against the single-track model's: " + (
                "; ".join(f"{label}, {s['speed_m_s']:g} m/s: {s['t90_s']:.3f} s against "
                          f"{s['single_track_t90_s']:.3f} s ({s['t90_ratio']:.2f}, within "
                          f"25%: {'yes' if s['checks']['t90_within_25pct'] else 'no'})"
                          for label, s in steer)) + "."
    return (markdown_table(head, rows) + "\n\n" + wrap(runs) + "\n"
            + made_by(src, STEP_VARIANTS))


VECTOR_ENV = "benchmarks/results/vector_env.json"
VECTOR_MODES = {"single": "one env", "process": "vector, processes", "thread": "vector, threads",
                "sync": "vector, in turn"}


def vector_env(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/vector_env.py's throughput of the vector env's modes
    against one env, with the load after every round."""
    r = src.json(VECTOR_ENV)
    rows = [[VECTOR_MODES.get(mode, mode),
             f"{f['realtime_factor']:.0f}x ({span(f['realtime_factor_rounds'], 0, suffix='x')})",
             "1" if mode == "single" else
             f"{f['over_single']:.2f} ({span(f['over_single_rounds'], 2)})",
             "1" if mode == "single" else f"{f['cpu_per_simulated_over_single']:.3f}"]
            for mode, f in r["runs"].items()]
    b = r["rollout_batches"]
    loads = ", ".join(number(x, 1) for x in r["load_average_1min_rounds"])
    text = (f"{r['num_envs']} scenes, {r['rounds']} interleaved rounds of "
            f"{r['episodes_per_round']} slot-policy episodes a run; 1-minute load at the start "
            f"and after each round: {loads}. Physics batches of one control period, "
            f"{r['num_envs']} scenes: `mj_step` in turn {b['serial_us']:.0f} us, one "
            f"`mujoco.rollout` call ({r['num_envs']} threads) {b['rollout_us']:.0f} us "
            f"({b['rollout_us'] / b['serial_us']:.2f} times as long).")
    return (markdown_table(["run", "real-time factor (median; range)",
                            "throughput over one env (median of rounds; range)",
                            "CPU seconds per simulated second, over one env's"], rows)
            + "\n\n" + wrap(text) + "\n" + made_by(src, VECTOR_ENV))


STARTUP_EVAL = "benchmarks/results/startup_eval.json"


def startup_eval(src: Sources) -> str:
    """benchmarks/README.md: benchmarks/startup_eval.py's start-up and evaluate --num-envs wall
    times."""
    r = src.json(STARTUP_EVAL)
    w, e = r["wall_seconds"], r["episodes"]

    def times(key: str) -> str:
        return f"{statistics.median(w[key]):.1f} s ({span(w[key], 1, suffix=' s')})"

    rows = [["`hrl-mujoco --version`", times("version")],
            [f"`hrl-mujoco evaluate --episodes {e} --num-envs 1`", times("evaluate_1")],
            [f"`hrl-mujoco evaluate --episodes {e} --num-envs 2`", times("evaluate_2")],
            ["`--num-envs 2` over `--num-envs 1`, same round (speed-up)",
             span(r["num_envs_2_over_1"], 2, suffix="x")]]
    loads = span(r["load_average_1min_runs"], 1)
    text = (f"Wall time of each command as a fresh process, median over {r['rounds']} rounds "
            f"(range), the evaluations alternating; 1-minute load {loads} before the commands. "
            f"The metrics of every evaluation are "
            + ("equal" if r["metrics_equal"] else "not all equal")
            + " (their JSON less wall time and provenance).")
    return (markdown_table(["command", "wall time"], rows) + "\n\n" + wrap(text) + "\n"
            + made_by(src, STARTUP_EVAL))


BLOCKS: dict[str, BlockSpec] = {
    "bench-speed": BlockSpec((BENCH,), bench_speed),
    "bench-render": BlockSpec((BENCH,), bench_render),
    "train-bench": BlockSpec((TRAIN_BENCH,), train_bench),
    "tyre-assist-cost": BlockSpec((TYRE_ASSIST,), tyre_assist_cost),
    "step-profile": BlockSpec((STEP_PROFILE,), step_profile),
    "step-variants": BlockSpec((STEP_VARIANTS,), step_variants),
    "vector-env": BlockSpec((VECTOR_ENV,), vector_env),
    "startup-eval": BlockSpec((STARTUP_EVAL,), startup_eval),
}
