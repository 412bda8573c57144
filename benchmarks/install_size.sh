#!/usr/bin/env bash
# The size of a fresh venv holding the project with its dev extras, for one torch build.
# Usage: bash benchmarks/install_size.sh VENV_DIR TORCH_SPEC
#   TORCH_SPEC: torch==2.13.0 (PyPI: the CUDA build on Linux), or a CPU-only wheel / the
#   command's --index-url form: "torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu"
set -euo pipefail
venv=$1; shift
cd "$(dirname "$0")/.."
python3 -m venv "$venv"
# shellcheck disable=SC2068
"$venv/bin/pip" install -q $@
"$venv/bin/pip" install -q -e ".[dev]" -c constraints.txt
"$venv/bin/python" -c "import torch; print('torch', torch.__version__)"
du -sh "$venv"
du -sh "$venv"/lib/python3*/site-packages/* | sort -h | tail -5
