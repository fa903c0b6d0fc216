#!/usr/bin/env bash
# The README's main command: installs the package (Rust core built by maturin) and runs a
# scored benchmark of the reference policies P1–P3 on the frozen suite v1/paper, then prints
# where the result JSON files and plots are. Extra arguments go to `uwarm benchmark`
# (e.g. --episodes 3, --out DIR). Python: $PYTHON, else the active virtualenv, else .venv/ in
# the repository (created on first use; see scripts/_common.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_common.sh

uw_python
uw_install

uw_phase "uwarm benchmark (P1, P2, P3 on 10 episodes each)" "under a minute"
# Results go to ./results (relative to the repository root, where this script runs); the
# installed package is imported, not the source tree.
"$PY" -c "import sys; from underwater_arm.cli import main; sys.exit(main(['benchmark'] + sys.argv[1:]))" "$@"
uw_phase_end
