"""A transfer study run again against the committed one: whether transfer.csv is byte for byte
the same, and how many of the cells' evaluation figures (all but the wall times) differ.
Writes OUT with the rerun's provenance record. Run from the repository root:

    python results/reproducibility/compare_transfer.py RERUN_DIR results/scenarios \
        results/reproducibility/scenarios_rerun.json
"""

import hashlib
import json
import sys
from pathlib import Path

if len(sys.argv) != 4:
    sys.exit("usage: python results/reproducibility/compare_transfer.py RERUN_DIR COMMITTED_DIR OUT")
rerun, committed, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


ours = {u["name"]: u for u in json.loads((rerun / "cells.json").read_text())["units"]}
cells = json.loads((committed / "cells.json").read_text())
compared, differing = 0, []
for unit in cells["units"]:
    for model, figures in unit["evaluations"].items():
        for key, value in figures.items():
            if isinstance(value, float) and "second" not in key:
                compared += 1
                if ours[unit["name"]]["evaluations"][model][key] != value:
                    differing.append(f"{unit['name']} {model} {key}")
record = {"committed": str(committed),
          "transfer_csv_equal": digest(rerun / "transfer.csv") == digest(committed / "transfer.csv"),
          "transfer_csv_sha256": digest(committed / "transfer.csv"),
          "figures_compared": compared, "figures_differing": differing,
          "rerun_provenance": json.loads((rerun / "cells.json").read_text())["provenance"]}
out.write_text(json.dumps(record, indent=1) + "\n")
print(out, record["transfer_csv_equal"], compared, len(differing))
