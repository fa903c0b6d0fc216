#!/usr/bin/env bash
# The test command (README, CI and developers all use this one): installs what the tests
# need, then runs the Rust tests of the core crates and pytest on the installed package.
# Python: $PYTHON, else the active virtualenv, else .venv/ in the repository (created on first
# use; see scripts/_common.sh). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_common.sh
_start=$SECONDS

uw_python
uw_install "test,rl"

uw_phase "Chromium, for the headless-browser test of the leaderboard page"
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  echo "   found $(command -v chromium || command -v chromium-browser)"
elif uw_is_root && command -v apt-get >/dev/null 2>&1; then
  echo "   installing Debian's chromium package (about 1 min, ~100 MB download)"
  apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null
elif uw_is_ci; then
  echo "   error: Chromium is missing and cannot be installed without root; in CI (CI=$CI) the page test" >&2
  echo "   fails rather than being skipped. Install it with: sudo apt-get install -y chromium" >&2
else
  echo "   Chromium is not installed, and installing it needs root: the leaderboard page test will be"
  echo "   SKIPPED. To include it: sudo apt-get install -y chromium"
fi

uw_phase "cargo test (core crates; reuses the dependencies built above in target/)" "11-15 min on 2 cores to compile the test crates (the kernel in every pack build, for the unit tests; nothing else), then seconds"
# The whole workspace, so that features resolve exactly as in the wheel's build (the bindings
# crate has no Rust tests): every dependency is reused, only the test binaries are compiled.
cargo test --release --workspace

uw_phase "pytest (the installed package)" "3-5 min on 2 cores"
# pytest imports the installed wheel: the source tree's python/ is not on sys.path.
# pytest exits 5 when it collects no test: that fails this script, as it should.
"$PY" -m pytest tests -q "$@"
uw_phase_end
echo "== all tests passed in $(((SECONDS - _start) / 60)) min $(((SECONDS - _start) % 60)) s"
