"""The committed 200-episode evaluations evaluated again on the machine this runs on, under
hrl-mujoco's default kernel setting and with the machine's own kernels:

    python results/reproducibility/kernel_evaluations.py

Evaluations: the slot rule (`hrl-mujoco evaluate --method slot-pid --episodes 200`, committed as
results/pipeline/eval_slot_pid.json) and Table I's hddqn-pid-lstm seed 0 greedy policy
(`hrl-mujoco evaluate --checkpoint results/table/cells/hddqn-pid-lstm__clean__seed0/policy.pt
--episodes 200`, committed in that cell's cell.json), both made on an AVX2 machine. For each,
how many of the numeric figures (all but wall times and provenance) differ from the committed
ones, and by how much at most (relative). Writes
results/reproducibility/kernels/evaluations_<machine simd>.json.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from hrl_mujoco.base.provenance import begin, provenance, simd_level

ROOT = Path(__file__).resolve().parents[2]
CELL = "results/table/cells/hddqn-pid-lstm__clean__seed0"
EVALUATIONS = {
    "slot-pid": (["--method", "slot-pid"], "results/pipeline/eval_slot_pid.json", None),
    "hddqn-pid-lstm seed 0": (["--checkpoint", f"{CELL}/policy.pt"], f"{CELL}/cell.json",
                              "metrics"),
}
SETTINGS = {"default": {}, "native": {"HRL_MUJOCO_NATIVE_KERNELS": "1"}}
CLEARED = ("HRL_MUJOCO_NATIVE_KERNELS", "ONEDNN_MAX_CPU_ISA", "ATEN_CPU_CAPABILITY")
NOT_COMPARED = ("wall_seconds", "provenance")


def figures(record: dict, prefix: str = "") -> dict[str, float]:
    """Every numeric figure of an evaluation record by its dotted key, timings left out."""
    out: dict[str, float] = {}
    for key, value in record.items():
        if key in NOT_COMPARED or "wall" in key:
            continue
        if isinstance(value, dict):
            out.update(figures(value, f"{prefix}{key}."))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[prefix + key] = float(value)
    return out


def compare(ours: dict, committed: dict) -> dict:
    a, b = figures(ours), figures(committed)
    keys = sorted(set(a) & set(b))
    rel = [abs(a[k] - b[k]) / abs(b[k]) if b[k] else abs(a[k] - b[k]) for k in keys
           if a[k] != b[k] and not (a[k] != a[k] and b[k] != b[k])]
    return {"figures": len(keys), "differing": len(rel), "largest_relative": max(rel, default=0.0)}


def main() -> int:
    begin("python results/reproducibility/kernel_evaluations.py")
    found: dict = {}
    with tempfile.TemporaryDirectory(prefix="kernel_evaluations_") as tmp:
        for name, (flags, committed_file, key) in EVALUATIONS.items():
            committed = json.loads((ROOT / committed_file).read_text())
            committed = committed[key] if key else committed
            for setting, extra in SETTINGS.items():
                env = {k: v for k, v in os.environ.items() if k not in CLEARED} | extra
                out = Path(tmp) / f"{setting}.json"
                subprocess.run([sys.executable, "-m", "hrl_mujoco.cli", "evaluate", *flags,
                                "--episodes", "200", "--seed", "0", "--quiet", "--json",
                                str(out)], env=env, cwd=ROOT, check=True,
                               stdout=subprocess.DEVNULL)
                ours = json.loads(out.read_text())
                found.setdefault(name, {"committed": committed_file})[setting] = {
                    "kernels": ours["provenance"]["machine"]["kernels"],
                    **compare(ours, committed)}
                print(name, setting, found[name][setting], flush=True)
    path = ROOT / "results/reproducibility/kernels" / f"evaluations_{simd_level()}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"evaluations": found, "provenance": provenance()}, indent=2)
                    + "\n")
    print(path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
