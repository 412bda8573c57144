"""docs/reproducibility.md's figures: the slot rule's returns and figures with other library
versions against the pinned ones (results/reproducibility/libraries).
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources, wrap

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


BLOCKS: dict[str, BlockSpec] = {
    "reproducibility-libraries": BlockSpec(LIBRARY_FILES, reproducibility_libraries),
}
