#!/usr/bin/env bash
# The README's main command: installs the package (Rust core built by maturin through pip) and
# runs a scored benchmark of the reference policies P1–P3 on the frozen suite v1/paper, then
# prints where the result JSON files and tracking-error plots are. Extra arguments go to
# `uwarm benchmark` (e.g. --episodes 3, --out DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

echo "== install: the underwater-arm package (builds the Rust core; a few minutes the first time)"
"$PY" -m pip install --disable-pip-version-check -q .

echo "== uwarm benchmark"
# Run from results/'s parent but import the installed package, not the source tree.
"$PY" -c "import sys; from underwater_arm.cli import main; sys.exit(main(['benchmark'] + sys.argv[1:]))" "$@"
