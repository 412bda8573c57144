"""The MPC tracker's published figures (results/mpc): PID against MPC over the same episodes,
under noise and on curved scenario files, the solve times against their target, and the bench
runs' real-time factors (docs/mpc.md, docs/performance.md, results/mpc/report.md, README.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from hrl_mujoco.eval.doc_blocks import markdown_table, number, span
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, meets, wrap

MPC = ("results/mpc/slot-pid.json", "results/mpc/slot-mpc.json")
BENCH_PAIR = ("results/mpc/bench.json", "results/mpc/bench_sample_period_0.05.json")
BENCH_RUNS = tuple(f"results/mpc/bench_machine_b/run{k}.json" for k in range(1, 7))


def mpc_tracking(src: Sources) -> str:
    """docs/mpc.md: the slot rule's 200 episodes with each tracker."""
    from hrl_mujoco.envs.config import ScenarioConfig

    pid, mpc = (src.json(n) for n in MPC)
    limits = ScenarioConfig().mpc  # the limits the violations count (eval/tracking.py)
    words = {"violations_jerk": f"jerk over {limits.jerk_max:g} m/s³",
             "violations_steer": "steer past its limit",
             "violations_steer_rate": f"steer rate over {limits.steer_rate_max:g} rad/s",
             "violations_accel": "acceleration outside its limits"}

    def column(m: dict[str, Any], fallbacks: str) -> list[str]:
        viol = m["violations"]
        over = [words[k] for k in words if m.get(k)]
        why = f" ({', '.join(over)})" if viol and over else ""
        return [f"{m['success_rate']:g} / {m['collision_rate']:g} %",
                f"{100 * m['lateral_rms_follow_m']:.2g} / {100 * m['lateral_rms_change_m']:.3g} cm",
                f"{m['jerk_lat_rms']:.2f} / {m['jerk_long_rms']:.2f} m/s³",
                f"{viol}{why} / {fallbacks}"]

    rows = zip(["success / collision", "lateral RMS, lane following / lane changes",
                "lateral / longitudinal jerk RMS", "control periods past the limits / fallbacks"],
               column(pid, "-"), column(mpc, str(mpc["mpc_fallbacks"])))
    return markdown_table(["", "PID (tuned)", "MPC"], [list(r) for r in rows])


def mpc_headline(src: Sources) -> str:
    """README: the MPC against PID in a sentence, from the same files as docs/mpc.md."""
    pid, mpc = (src.json(n) for n in MPC)

    def cm(m: dict[str, Any]) -> str:
        return (f"{100 * m['lateral_rms_follow_m']:.2g} / "
                f"{100 * m['lateral_rms_change_m']:.3g} cm")

    return wrap(
        "MPC against PID tracking, the slot rule over the same 200 episodes "
        "(`results/mpc/report.md`, docs/mpc.md): lateral RMS error "
        f"{cm(mpc)} (lane following / lane changes) against {cm(pid)}, lateral jerk RMS "
        f"{mpc['jerk_lat_rms']:.2f} against {pid['jerk_lat_rms']:.2f} m/s³, at "
        f"{span(_runs(src, BENCH_RUNS, 'mpc_realtime_factor'), 0, suffix='x')} real time "
        f"against the PID env's {span(_runs(src, BENCH_RUNS, 'realtime_factor'), 0, suffix='x')}"
        " in the same runs (docs/performance.md).")


def _runs(src: Sources, names: tuple[str, ...], key: str) -> list[float]:
    return [src.json(n)[key] for n in names]


def realtime_factors(src: Sources) -> str:
    """docs/performance.md: the real-time figures of the committed bench files."""
    every = BENCH_PAIR + BENCH_RUNS
    pair = _runs(src, BENCH_PAIR, "realtime_factor")
    rows = [
        ["env with the slot policy (`realtime_factor`)",
         (f"{pair[0]:.0f}x (bench.json) and {pair[1]:.0f}x (bench_sample_period_0.05.json); "
          f"{span(_runs(src, BENCH_RUNS, 'realtime_factor'), 0, suffix='x')} (the six runs)")],
        ["the same model stepped bare (`raw_mj_step_realtime_factor`)",
         span(_runs(src, every, "raw_mj_step_realtime_factor"), 0, suffix="x")],
        ["env over bare `mj_step`, same run (`env_over_raw`)",
         span(_runs(src, every, "env_over_raw"), 2)],
        ["env over highway-env (2 lanes, 3 other cars, 30 Hz), same run",
         span(_runs(src, every, "env_over_highway_env"), 1, suffix="x")],
        ["CommonRoad single-track / kinematic model over the MuJoCo env, same run",
         span(_runs(src, every, "single_track_over_mujoco"), 2, suffix="x") + " / "
         + span(_runs(src, every, "kinematic_over_mujoco"), 2, suffix="x")],
        ["env with the MPC tracker (`mpc_realtime_factor`)",
         (f"{src.json(BENCH_PAIR[0])['mpc_realtime_factor']:.1f}x (bench.json); "
          f"{span(_runs(src, BENCH_RUNS, 'mpc_realtime_factor'), 0, suffix='x')} (the six runs); "
          f"{src.json(BENCH_PAIR[1])['mpc_realtime_factor']:.1f}x with a 0.05 s MPC sample "
          f"period")],
        ["MPC solve time, the six runs",
         (f"p50 {span(_runs(src, BENCH_RUNS, 'mpc_solve_cpu_ms_p50'), 2)} ms, p99 "
          f"{span(_runs(src, BENCH_RUNS, 'mpc_solve_cpu_ms_p99'), 2)} ms CPU time, largest "
          f"{span(_runs(src, BENCH_RUNS, 'mpc_solve_cpu_ms_max'), 2)} ms")],
    ]
    return markdown_table(["what", "figure"], rows)


MPC_RUNS = (*MPC, "results/mpc/slot-mpc_sample_period_0.05.json")


def mpc_comparison(src: Sources) -> str:
    """results/mpc/report.md: PID and the MPC at two sample periods over the same episodes."""
    runs = [src.json(n) for n in MPC_RUNS]
    dash = "–"

    def row(title: str, figure: Callable[[dict[str, Any]], str], mpc_only: bool = False) -> list:
        return [title, *(dash if mpc_only and k == 0 else figure(m) for k, m in enumerate(runs))]

    def cm(key: str) -> Callable[[dict[str, Any]], str]:
        return lambda m: f"{100 * m[key]:.2f}"

    def fixed(key: str, decimals: int) -> Callable[[dict[str, Any]], str]:
        return lambda m: f"{m[key]:.{decimals}f}"

    def count(key: str) -> Callable[[dict[str, Any]], str]:
        return lambda m: str(m[key])

    rows = [row("success %", fixed("success_rate", 1)),
            row("collision %", fixed("collision_rate", 1)),
            row("lane invasion %", fixed("lane_invasion_rate", 1)),
            row("lateral RMS, lane following [cm]", cm("lateral_rms_follow_m")),
            row("lateral RMS, lane changes [cm]", cm("lateral_rms_change_m")),
            row("... sharp (10 m, 13 km/h) [cm]", cm("lateral_rms_change_sharp_m")),
            row("... normal (12 m, 15 km/h) [cm]", cm("lateral_rms_change_normal_m")),
            row("... wide (14 m, 17 km/h) [cm]", cm("lateral_rms_change_wide_m")),
            row("largest lateral error [cm]", cm("lateral_max_m")),
            row("lateral jerk RMS [m/s³]", fixed("jerk_lat_rms", 3)),
            row("longitudinal jerk RMS [m/s³]", fixed("jerk_long_rms", 3)),
            row("lateral accel p95 [m/s²]", fixed("accel_lat_p95", 2)),
            row("comfort fraction", fixed("comfort_fraction", 3)),
            row("steer > limit (periods)", count("violations_steer")),
            row("steer rate > 3 rad/s", count("violations_steer_rate")),
            row("accel outside [-3.5, 2] m/s²", count("violations_accel")),
            row("jerk beyond ±4 m/s³", count("violations_jerk")),
            row("MPC fallbacks", count("mpc_fallbacks"), True),
            row("MPC solves", count("mpc_solves"), True),
            *(row(f"solve {clock} {q} [ms]", fixed(f"mpc_solve_{key}ms_{q}", 2), True)
              for clock, key in (("CPU", "cpu_"), ("wall", "")) for q in ("p50", "p99", "max")),
            row("mean episode [s]", fixed("mean_episode_seconds", 1)),
            row("wall time, 200 episodes [s]", fixed("wall_seconds", 0))]
    return markdown_table(["figure", "PID (tuned)", "MPC, 0.1 s (default)", "MPC, 0.05 s"], rows)


def mpc_targets(src: Sources) -> str:
    """results/mpc/report.md: the MPC's targets against the PID over the same 200 episodes,
    each judged from the files."""
    pid, mpc, fine = (src.json(n) for n in MPC_RUNS)

    def at_most(title: str, key: str, scale: float, unit: str, decimals: int) -> str:
        ours, theirs = mpc[key] * scale, pid[key] * scale
        return (f"- {title} at most the PID's: {ours:.{decimals}f} against "
                f"{theirs:.{decimals}f} {unit}, {meets(ours, theirs, at_least=False)}")

    violations = sum(mpc[f"violations_{k}"] for k in ("steer", "steer_rate", "accel", "jerk"))
    lines = [at_most("lateral RMS in lane following", "lateral_rms_follow_m", 100, "cm", 2),
             *(at_most(f"lateral RMS in the {kind} lane change", f"lateral_rms_change_{kind}_m",
                       100, "cm", 2) for kind in ("sharp", "normal", "wide")),
             at_most("lateral jerk RMS", "jerk_lat_rms", 1, "m/s³", 3),
             at_most("longitudinal jerk RMS", "jerk_long_rms", 1, "m/s³", 3),
             (f"- no limit violated: {violations} control periods past a limit, "
             f"{meets(violations, 0, at_least=False)} (the PID's car: "
             f"{pid['violations_jerk']} periods of jerk beyond 4 m/s³, a limit it was not "
             f"built to keep)"),
             (f"- no fallback: {mpc['mpc_fallbacks']} of {mpc['mpc_solves']} solves, "
             f"{meets(mpc['mpc_fallbacks'], 0, at_least=False)}"),
             (f"- with a 0.05 s sample period: lateral RMS {100 * fine['lateral_rms_follow_m']:.2f}"
             f" / {100 * fine['lateral_rms_change_m']:.2f} cm (following / lane changes), "
             f"jerk RMS {fine['jerk_lat_rms']:.2f} / {fine['jerk_long_rms']:.2f} m/s³ "
             f"(lateral / longitudinal)")]
    return "\n".join(lines)


SOLVE_TIMES = "results/mpc/solve_times.json"
SOLVE_BUDGET_MS = 2.0  # the target: a solve's p99 within 2 ms on one core


def mpc_solve_times(src: Sources) -> str:
    """results/mpc/report.md: benchmarks/mpc_solve_times.py's percentiles and the target."""
    t = src.json(SOLVE_TIMES)
    over = round(t["share_over_budget_cpu"] * t["solves"])
    text = (f"{t['episodes']} slot-mpc episodes, {t['solves']:,} solves (a solve: reference, "
            f"condensing and both QPs of one sample period), {t['fallbacks']} fallbacks. CPU "
            f"time p50 {t['mpc_solve_cpu_ms_p50']:.2f} ms, p99 {t['mpc_solve_cpu_ms_p99']:.2f} "
            f"ms, max {t['mpc_solve_cpu_ms_max']:.2f} ms ({over} of the solves over "
            f"{SOLVE_BUDGET_MS:g} ms); wall time p50 {t['mpc_solve_ms_p50']:.2f} ms, p99 "
            f"{t['mpc_solve_ms_p99']:.2f} ms, max {t['mpc_solve_ms_max']:.2f} ms. Target p99 <= "
            f"{SOLVE_BUDGET_MS:g} ms on one core (CPU time): "
            f"{meets(t['mpc_solve_cpu_ms_p99'], SOLVE_BUDGET_MS, at_least=False)}.")
    return wrap(text) + "\n\n" + made_by(src, SOLVE_TIMES)


MPC_NOISE = ("results/mpc/slot-pid_noise.json", "results/mpc/slot-mpc_noise.json",
             "results/mpc/outcome_split_slot-pid_noise.json",
             "results/mpc/outcome_split_slot-mpc_noise.json")


def mpc_noise(src: Sources) -> str:
    """results/mpc/report.md: PID and MPC under observation noise, the successful episodes'
    smoothness apart (benchmarks/outcome_split.py), and the two success rates compared."""
    from scipy import stats

    pid, mpc, pid_split, mpc_split = (src.json(n) for n in MPC_NOISE)

    def pair(figure: Callable[[dict[str, Any]], str]) -> list[str]:
        return [figure(pid), figure(mpc)]

    def split(key: str, outcome: str, fmt: str) -> list[str]:
        return [format(d[outcome][key], fmt) for d in (pid_split, mpc_split)]

    rows = [["success %", *pair(lambda m: f"{m['success_rate']:.1f}")],
            ["collision %", *pair(lambda m: f"{m['collision_rate']:.1f}")],
            ["lateral RMS, lane following / lane changes [cm]",
             *pair(lambda m: f"{100 * m['lateral_rms_follow_m']:.2f} / "
                             f"{100 * m['lateral_rms_change_m']:.2f}")],
            ["lateral jerk RMS, all episodes [m/s³]", *pair(lambda m: f"{m['jerk_lat_rms']:.2f}")],
            ["longitudinal jerk RMS, all episodes [m/s³]",
             *pair(lambda m: f"{m['jerk_long_rms']:.2f}")],
            ["lateral jerk RMS, successful episodes [m/s³]", *split("jerk_lat_rms", "success", ".2f")],
            ["longitudinal jerk RMS, successful episodes [m/s³]",
             *split("jerk_long_rms", "success", ".2f")],
            ["longitudinal jerk RMS, the other episodes [m/s³]",
             *split("jerk_long_rms", "other", ".1f")],
            ["jerk beyond 4 m/s³, successful / other episodes (periods)",
             *[f"{d['success']['violations_jerk']} / {d['other']['violations_jerk']}"
               for d in (pid_split, mpc_split)]],
            ["accel outside the limits, successful / other episodes (periods)",
             *[f"{d['success']['violations_accel']} / {d['other']['violations_accel']}"
               for d in (pid_split, mpc_split)]],
            ["MPC fallbacks", "-", str(mpc["mpc_fallbacks"])]]
    n1, n2 = pid["episodes"], mpc["episodes"]
    k1, k2 = (round(m["success_rate"] * m["episodes"] / 100.0) for m in (pid, mpc))
    pooled = (k1 + k2) / (n1 + n2)
    z = (k1 / n1 - k2 / n2) / math.sqrt(pooled * (1.0 - pooled) * (1.0 / n1 + 1.0 / n2))
    p = 2.0 * stats.norm.sf(abs(z))
    others = ", ".join(f"{d['policy']} {d['other']['episodes']}" for d in (pid_split, mpc_split))
    text = (f"Success, PID against MPC: {k1} of {n1} against {k2} of {n2} episodes, two "
            f"proportions z = {z:.2f}, p = {p:.2f}. The other episodes ({others}) are "
            f"{', '.join(sorted(set(mpc['terminations']) - {'success'}))} "
            f"(`terminations` of the MPC's file).")
    return (markdown_table(["figure", "PID", "MPC"], rows) + "\n\n" + wrap(text))


def mpc_bench_runs(src: Sources) -> str:
    """results/mpc/report.md: the six bench runs, PID and MPC env beside bare mj_step."""
    rows = []
    for name in BENCH_RUNS:
        b = src.json(name)
        rows.append([f"`{name.removeprefix('results/mpc/')}`",
                     f"{b['raw_mj_step_realtime_factor']:.0f}x", f"{b['realtime_factor']:.0f}x",
                     f"{b['mpc_realtime_factor']:.1f}x",
                     f"{b['mpc_realtime_factor'] / b['raw_mj_step_realtime_factor']:.2f}",
                     f"{b['mpc_over_pid']:.2f}",
                     f"{b['mpc_solve_ms_p50']:.2f} / {b['mpc_solve_ms_p99']:.2f} ms"])
    return markdown_table(["run", "bare mj_step", "PID env", "MPC env", "MPC / bare",
                           "MPC / PID", "solve p50 / p99 wall"], rows)


# The scenario files of results/mpc/curved, in its table's order.
CURVED_FILES = ("FRA_Anglet-1_1_T-1", "USA_US101-3_3_T-1", "USA_US101-4_1_T-1",
                "DEU_A9-3_1_T-1", "ZAM_Tutorial-1_1_T-1", "ZAM_Merge-1_1_T-1")
CURVED = tuple(f"results/mpc/curved/{f}_{c}.json" for f in CURVED_FILES for c in ("pid", "mpc"))


def mpc_curved(src: Sources) -> str:
    """The rule on each scenario file tracked by the PID pair and by the MPC (one episode)."""
    rows = []
    for name in CURVED:
        d = src.json(name)
        e = d["per_episode"][0]
        mpc = d["controller"] == "mpc"
        solves = (f"{number(d['mpc_solve_cpu_ms_p50'], 2)} / {number(d['mpc_solve_cpu_ms_p95'], 2)}"
                  f" / {number(d['mpc_solve_cpu_ms_max'], 2)} ({number(d['mpc_solve_ms_p50'], 2)}"
                  f" / {number(d['mpc_solve_ms_p95'], 2)} / {number(d['mpc_solve_ms_max'], 2)}),"
                  f" {d['mpc_fallbacks']}") if mpc else "-"
        rows.append([e["scenario_id"], "MPC" if mpc else "PID",
                     f"{e['termination']} at {number(e['time_s'], 2)} s",
                     number(e["peak_offset_follow_m"], 3), number(e["rms_offset_follow_m"], 3),
                     number(e["peak_path_error_m"], 3), number(e["rms_jerk"], 2), solves])
    return markdown_table(["file", "tracker", "end", "peak offset, following [m]",
                           "RMS offset, following [m]", "peak path error [m]",
                           "RMS jerk [m/s^3]",
                           "solve CPU ms p50 / p95 / max (wall), fallbacks"], rows)


BLOCKS: dict[str, BlockSpec] = {
    "mpc-tracking": BlockSpec(MPC, mpc_tracking),
    "mpc-headline": BlockSpec(MPC + BENCH_RUNS, mpc_headline),
    "mpc-comparison": BlockSpec(MPC_RUNS, mpc_comparison),
    "mpc-targets": BlockSpec(MPC_RUNS, mpc_targets),
    "mpc-solve-times": BlockSpec((SOLVE_TIMES,), mpc_solve_times),
    "mpc-noise": BlockSpec(MPC_NOISE, mpc_noise),
    "mpc-bench-runs": BlockSpec(BENCH_RUNS, mpc_bench_runs),
    "mpc-curved": BlockSpec(CURVED, mpc_curved),
    "realtime-factors": BlockSpec(BENCH_PAIR + BENCH_RUNS, realtime_factors),
}
