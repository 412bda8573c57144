"""Table I's hddqn-pid-lstm seed 0 trained again from scratch under each torch kernel setting, on
the machine this runs on, against the committed cell (made on an AVX2 machine):

    python results/reproducibility/kernel_settings.py [--episodes 2000] [--out DIR]

Settings: ``default`` (hrl-mujoco's own: oneDNN capped at AVX2, hrl_mujoco/base/kernels.py),
``native`` (HRL_MUJOCO_NATIVE_KERNELS=1: the machine's own kernels), ``aten_avx2_only``
(native oneDNN, torch's ATen kernels at AVX2: ATEN_CPU_CAPABILITY=avx2) and
``onednn_and_aten_avx2`` (both capped). Each runs ``hrl-mujoco train --method hddqn-pid-lstm
--seed 0 --episodes N`` in a fresh process and is compared with the committed
results/table/cells/hddqn-pid-lstm__clean__seed0/run/progress.csv: whether its first N rows are
byte for byte the same, and the first episode whose row differs. Writes
results/reproducibility/kernels/<machine simd>.json with the provenance record (which names the
machine's instruction set).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from hrl_mujoco.base.provenance import begin, provenance, simd_level

HERE = Path(__file__).resolve().parent
COMMITTED = HERE.parent / "table/cells/hddqn-pid-lstm__clean__seed0/run/progress.csv"
SETTINGS = {
    "default": {},
    "native": {"HRL_MUJOCO_NATIVE_KERNELS": "1"},
    "aten_avx2_only": {"HRL_MUJOCO_NATIVE_KERNELS": "1", "ATEN_CPU_CAPABILITY": "avx2"},
    "onednn_and_aten_avx2": {"ATEN_CPU_CAPABILITY": "avx2"},
}
CLEARED = ("HRL_MUJOCO_NATIVE_KERNELS", "ONEDNN_MAX_CPU_ISA", "ATEN_CPU_CAPABILITY")


def compare(run: Path, episodes: int) -> dict:
    ours = run.read_text().splitlines()
    theirs = COMMITTED.read_text().splitlines()[:episodes + 1]  # the header and N rows
    first = next((i - 1 for i, (a, b) in enumerate(zip(ours, theirs)) if a != b), None)
    return {"rows": len(ours) - 1, "identical": ours == theirs, "first_differing_episode": first,
            "sha256": hashlib.sha256(run.read_bytes()).hexdigest()}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--out", default=str(HERE / "kernels"))
    ns = p.parse_args()
    begin(" ".join(["python", "results/reproducibility/kernel_settings.py", *sys.argv[1:]]))
    found = {}
    with tempfile.TemporaryDirectory(prefix="kernel_settings_") as tmp:
        for name, extra in SETTINGS.items():
            env = {k: v for k, v in os.environ.items() if k not in CLEARED} | extra
            run = Path(tmp) / name
            subprocess.run([sys.executable, "-m", "hrl_mujoco.cli", "train", "--method",
                            "hddqn-pid-lstm", "--seed", "0", "--episodes", str(ns.episodes),
                            "--out", str(run), "--quiet"], env=env, check=True)
            kernels = json.loads((run / "config.json").read_text())["provenance"]["machine"]
            found[name] = {"environment": extra, "recorded": kernels["kernels"],
                           **compare(run / "progress.csv", ns.episodes)}
            print(name, found[name], flush=True)
    out = Path(ns.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{simd_level()}.json"
    path.write_text(json.dumps({"episodes": ns.episodes, "committed": str(COMMITTED.relative_to(
        HERE.parent.parent)), "settings": found, "provenance": provenance()}, indent=2) + "\n")
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
