#!/usr/bin/env bash
# Score the reference policies P1–P3 and every trained model in baselines/rl/models/ on all
# v1 suites, add them to the leaderboard (leaderboard/entries/), and rebuild it.
# Needs the package installed (pip install .) with the environments and policies.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
uwarm() { "$PY" -c "import sys; from underwater_arm.cli import main; sys.exit(main(sys.argv[1:]))" "$@"; }

SUITES=(--suite v1/paper --suite v1/randomized --suite v1/current)
for p in pid rbf-smc rbf-smc-model; do
  uwarm evaluate --policy "$p" "${SUITES[@]}" --out results/entries --entry
done
shopt -s nullglob
for m in baselines/rl/models/*.zip; do
  uwarm evaluate --policy "$m" "${SUITES[@]}" --out results/entries --entry
done
uwarm leaderboard
