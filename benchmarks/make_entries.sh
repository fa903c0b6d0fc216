#!/usr/bin/env bash
# Score the reference policies P1–P3, the model-based controllers (computed torque, MPC) and every RL policy in baselines/rl/models/ on all v1 suites,
# add them to the leaderboard (leaderboard/entries/), and rebuild it.
# RL policies are scored from their ONNX exports (<name>.onnx + <name>.onnx.json), which run as
# data: no code from a model file executes. A model that has only its SB3 .zip is exported first
# with `uwarm export`, which reads the zip's weights only (torch weights_only, metadata as JSON).
# Needs the package installed (pip install '.[rl]': the export needs torch and stable-baselines3).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
uwarm() { "$PY" -c "import sys; from underwater_arm.cli import main; sys.exit(main(sys.argv[1:]))" "$@"; }

SUITES=(--suite v1/paper --suite v1/randomized --suite v1/current)
for p in pid rbf-smc rbf-smc-model computed-torque mpc; do
  uwarm evaluate --policy "$p" "${SUITES[@]}" --out results/entries --entry
done
shopt -s nullglob
for z in baselines/rl/models/*.zip; do
  if [[ ! -f "${z%.zip}.onnx" ]]; then
    uwarm export --policy "$z" --out "${z%.zip}.onnx"
  fi
done
for m in baselines/rl/models/*.onnx; do
  uwarm evaluate --policy "$m" "${SUITES[@]}" --out results/entries --entry
done
uwarm leaderboard
