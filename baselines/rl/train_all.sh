#!/usr/bin/env bash
# Train the four RL entries with the budgets of their configs (on a 2-core machine, measured
# with a stand-in env: SAC/TD3 about 80 env steps/s, PPO about 1000: roughly 10 + 10 + 6 + 4 min
# plus the env's own cost), save them in baselines/rl/models/, then score them and rebuild the
# leaderboard with benchmarks/make_entries.sh. Extra arguments go to every train.py call
# (e.g. --steps 5000 for a smoke run, --tensorboard runs/).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-python3}
for c in ppo sac td3 residual_sac; do
  echo "== train $c"
  "$PY" baselines/rl/train.py --config "baselines/rl/configs/$c.toml" "$@"
done
