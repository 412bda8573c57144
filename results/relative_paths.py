"""Rewrites the committed result files so that they record no path of the machine that made
them: paths inside a study's folder become relative to it (``cells/<cell>/run``), a run's
``out`` (config.json, policy.pt) becomes ".", and a study's recorded command names the folder
it is committed in. Run from the repository root: ``python results/relative_paths.py``; a
second run changes nothing."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import torch

# Where each committed study was made (its recorded --out) and where it is committed.
ROOTS = {"/work/grid": "results/table_earlier_car", "/work/grid6": "results/table_earlier_car",
         "/work/scenarios14": "results/scenarios", "/work/transfer14": "results/transfer/dense",
         "/work/icy14": "results/transfer/icy", "/tmp/t24_big": "results/commonroad/transfer"}
ABSOLUTE = re.compile(r"/(?:work|tmp|home)/[^\s\"'`,)]+")


def relative(text: str, study: str) -> str:
    def swap(match: re.Match) -> str:
        path = match.group(0)
        for made, committed in sorted(ROOTS.items(), key=lambda kv: -len(kv[0])):
            if committed != study:
                continue
            if path == made:
                return committed
            if path.startswith(made + "/"):
                return path[len(made) + 1:]
        return path

    return ABSOLUTE.sub(swap, text)


def run_out_json(path: Path) -> bool:
    """A run's config.json: its one ``"out"`` (the run folder itself) written as "."."""
    text = path.read_text()
    new = re.sub(r'"out": "[^"]*"', '"out": "."', text)
    if new == text:
        return False
    json.loads(new)  # still JSON
    path.write_text(new)
    return True


def policy_out(path: Path) -> bool:
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    if ckpt.get("args", {}).get("out", ".") == ".":
        return False
    ckpt["args"]["out"] = "."
    torch.save(ckpt, path)
    return True


def main() -> int:
    changed = []
    for study in sorted(set(ROOTS.values())):
        folder = Path(study)
        for path in sorted(folder.rglob("*")):
            if path.suffix in (".json", ".md") and path.is_file():
                text = path.read_text()
                new = relative(text, study)
                if new != text:
                    path.write_text(new)
                    changed.append(path)
                if path.name == "config.json" and path.parent.name == "run" and run_out_json(path):
                    changed.append(path)
            elif path.name == "policy.pt" and policy_out(path):
                changed.append(path)
    left = [str(p) for p in Path("results").rglob("*") if p.suffix in (".json", ".md")
            and p.is_file() and ABSOLUTE.search(p.read_text())]
    print(f"{len(set(changed))} files rewritten; absolute paths left in: {left or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
