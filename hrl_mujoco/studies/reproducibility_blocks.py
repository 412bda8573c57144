"""docs/reproducibility.md's figures: the slot rule's returns and figures with other library
versions against the pinned ones (results/reproducibility/libraries), and Table I's
hddqn-pid-lstm seed 0 trained again on an AVX-512 machine under each torch kernel setting
(results/reproducibility/kernels).
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, wrap

LIBRARY_RUNS = "results/reproducibility/libraries"
LIBRARY_VARIANTS = ("numpy_2.3.5_scipy_1.15.3", "mujoco_3.17.0", "python_3.12")
LIBRARY_FILES = tuple(f"{LIBRARY_RUNS}/{n}.json" for n in ("pinned", *LIBRARY_VARIANTS))


def _differences(ours: list[float], pinned: list[float]) -> str:
    """How many of the values differ from the pinned run's, and by how much at most."""
    rel = [abs(a - b) / abs(b) if b else abs(a - b) for a, b in zip(ours, pinned) if a != b]
    if not rel:
        return f"0 of {len(pinned)}"
    return f"{len(rel)} of {len(pinned)}, up to {max(rel):.1e}"


def reproducibility_libraries(src: Sources) -> str:
    """docs/reproducibility.md: the slot rule's returns and figures with other library versions
    against constraints.txt's on Python 3.11 (results/reproducibility/slot_rule_figures.py)."""
    pinned = src.json(LIBRARY_FILES[0])
    base_libs = pinned["provenance"]["libraries"]
    rows = []
    for name in LIBRARY_FILES[1:]:
        run = src.json(name)
        libs = run["provenance"]["libraries"]
        changed = ", ".join(f"{k} {libs[k]}" for k in libs if libs[k] != base_libs.get(k))
        row = [changed]
        for method in ("slot-pid", "slot-mpc"):
            keys = list(pinned[method]["figures"])
            row += [_differences(run[method]["returns"], pinned[method]["returns"]),
                    _differences([run[method]["figures"][k] for k in keys],
                                 [pinned[method]["figures"][k] for k in keys])]
        rows.append(row)
    lib = ", ".join(f"{k} {base_libs[k]}" for k in ("mujoco", "numpy", "scipy", "python"))
    return (markdown_table(["apart from the pinned versions", "slot-pid returns",
                            "slot-pid figures", "slot-mpc returns", "slot-mpc figures"], rows)
            + "\n\n" + wrap(f"Differing values of each run against `{LIBRARY_FILES[0]}` "
                            f"({lib}), relative; every file's provenance names the machine "
                            f"({pinned['provenance']['machine']['simd']}) and its command."))


KERNEL_RUNS = ("results/reproducibility/kernels/AVX512_SKX.json",)
KERNEL_SETTINGS = {
    "default": "hrl-mujoco's default: oneDNN capped at AVX2",
    "native": "HRL_MUJOCO_NATIVE_KERNELS=1 (the machine's own kernels)",
    "aten_avx2_only": "native oneDNN, ATEN_CPU_CAPABILITY=avx2",
    "onednn_and_aten_avx2": "oneDNN capped, ATEN_CPU_CAPABILITY=avx2",
}


def reproducibility_kernels(src: Sources) -> str:
    """docs/reproducibility.md: each kernel setting's training run against the committed cell
    (results/reproducibility/kernel_settings.py)."""
    rows = []
    for name in KERNEL_RUNS:
        run = src.json(name)
        for setting, label in KERNEL_SETTINGS.items():
            found = run["settings"][setting]
            first = found["first_differing_episode"]
            rows.append([label, f"{found['rows']} of {run['episodes']}",
                         "byte for byte" if found["identical"] else f"from episode {first}",
                         f"`{found['sha256'][:12]}`"])
    simd = src.json(KERNEL_RUNS[0])["provenance"]["machine"]["simd"]
    return (markdown_table(["setting", "episodes", "progress.csv as the committed cell",
                            "sha256"], rows)
            + "\n\n" + wrap(f"Made on the {simd} machine by `python "
                            f"results/reproducibility/kernel_settings.py` ({KERNEL_RUNS[0]})."))


TUNE_PID_KINDS = "results/reproducibility/tune_pid_bmw_320i"
TUNE_PID_RUNS = ("", "_avx512", "_avx512_numpy_without_avx512")  # gains<run>.json, report<run>.json
TUNE_PID_FILES = tuple(f"{TUNE_PID_KINDS}/{kind}{run}.json" for run in TUNE_PID_RUNS
                       for kind in ("gains", "report"))


def _numbers(record: dict, prefix: str = "") -> dict[str, float]:
    """A gains file's numbers by their dotted keys (its provenance left out)."""
    out: dict[str, float] = {}
    for key, value in record.items():
        if key == "provenance":
            continue
        if isinstance(value, dict):
            out.update(_numbers(value, f"{prefix}{key}."))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[prefix + key] = float(value)
    return out


def reproducibility_tune_pid(src: Sources) -> str:
    """docs/reproducibility.md: the BMW 320i's tune-pid gains made on an AVX-512 machine, with
    numpy's AVX-512 paths and without, against the AVX2 machine's."""
    def simd(run: str) -> str:  # the report file of the same run records the machine
        return src.json(f"{TUNE_PID_KINDS}/report{run}.json")["provenance"]["machine"]["simd"]

    ref = _numbers(src.json(f"{TUNE_PID_KINDS}/gains.json"))
    rows = []
    for run in TUNE_PID_RUNS[1:]:
        ours = _numbers(src.json(f"{TUNE_PID_KINDS}/gains{run}.json"))
        rows.append([f"`gains{run}.json` ({simd(run)})",
                     _differences([ours[k] for k in ref], list(ref.values()))])
    return markdown_table([f"against `gains.json` ({simd('')})", "values that differ"], rows)


KERNEL_EVALUATIONS = ("results/reproducibility/kernels/evaluations_AVX512_SKX.json",)


def reproducibility_kernel_evaluations(src: Sources) -> str:
    """docs/reproducibility.md: the committed 200-episode evaluations made again on the AVX-512
    machine under each kernel setting (results/reproducibility/kernel_evaluations.py)."""
    run = src.json(KERNEL_EVALUATIONS[0])
    rows = []
    for name, found in run["evaluations"].items():
        for setting in ("default", "native"):
            f = found[setting]
            differ = (f"0 of {f['figures']}" if not f["differing"] else
                      f"{f['differing']} of {f['figures']}, up to {f['largest_relative']:.1e}")
            rows.append([name, f"`{found['committed']}`", setting, differ])
    return markdown_table(["evaluation (200 episodes)", "committed (AVX2)", "kernels",
                           "figures that differ"], rows)


KERNEL_COST = ("benchmarks/results/kernel_cost.json",)


def kernel_cost(src: Sources) -> str:
    """docs/performance.md: training and evaluation wall seconds with oneDNN capped at AVX2
    (the default) and with the machine's own kernels (benchmarks/kernel_cost.py)."""
    run = src.json(KERNEL_COST[0])
    rows = []
    for what, label in (("train", f"train hddqn-pid-lstm, {run['episodes']} episodes"),
                        ("evaluate", f"evaluate it, {run['eval_episodes']} episodes")):
        pinned = ", ".join(f"{t:.1f}" for t in run["seconds"]["pinned"][what])
        native = ", ".join(f"{t:.1f}" for t in run["seconds"]["native"][what])
        rows.append([label, pinned, native, f"{run['native_over_pinned'][what]:.3f}"])
    return (markdown_table(["run", "capped at AVX2 [s]", "native [s]", "native / capped (best)"],
                           rows)
            + "\n\n" + made_by(src, KERNEL_COST[0]))


BLOCKS: dict[str, BlockSpec] = {
    "kernel-cost": BlockSpec(KERNEL_COST, kernel_cost),
    "reproducibility-kernel-evaluations": BlockSpec(KERNEL_EVALUATIONS,
                                                    reproducibility_kernel_evaluations),
    "reproducibility-tune-pid": BlockSpec(TUNE_PID_FILES, reproducibility_tune_pid),
    "reproducibility-libraries": BlockSpec(LIBRARY_FILES, reproducibility_libraries),
    "reproducibility-kernels": BlockSpec(KERNEL_RUNS, reproducibility_kernels),
}
