#!/usr/bin/env bash
# Train every RL config of baselines/rl/configs/ on the Rust batch, all training seeds of each
# (docs/rl.md has the budgets and how long each takes on a 2-core machine), then aggregate the
# curves and ship the best seed of each as baselines/rl/models/<config>.zip (baselines/rl/curves.py).
# Score them afterwards with benchmarks/make_entries.sh. Extra arguments go to every train.py call
# (e.g. --steps 20000 for a smoke run, --resume to continue interrupted seeds).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-python3}
for c in residual_ppo ppo sac td3; do
  echo "== train $c"
  "$PY" baselines/rl/train.py --config "baselines/rl/configs/$c.toml" --all-seeds "$@"
done
"$PY" baselines/rl/curves.py
