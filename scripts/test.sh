#!/usr/bin/env bash
# The test command (README, CI and developers all use this one): installs what the tests
# need, then runs the Rust tests of the core crates and pytest on the installed package.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

echo "== install: package with test and rl extras"
"$PY" -m pip install --disable-pip-version-check -q --upgrade pip >/dev/null 2>&1 || true
"$PY" -m pip install --disable-pip-version-check -q ".[test,rl]"

echo "== Chromium (Debian package), for the headless-browser test of the leaderboard page"
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null
  else
    echo "chromium is missing: run 'sudo apt-get install chromium' (the page test needs it)" >&2
  fi
fi

echo "== cargo test (core crates)"
cargo test --release --workspace --exclude underwater-arm-py

echo "== pytest (installed package)"
# Run from tests/ so that the installed package, not the source tree, is imported.
# pytest exits 5 when it collects no test: that fails this script, as it should.
"$PY" -m pytest tests -q "$@"
