#!/usr/bin/env python3
"""Score a model trained by train.py on frozen suites, applying its saved observation
normalisation and action repeat (agent.TrainedPolicy), through the benchmark's own runner
(``underwater_arm.benchmark.runner.run_suite``: same episodes, same metric as ``uwarm evaluate``).

    python baselines/rl/score.py baselines/rl/models/residual_ppo.zip [--suite v1/paper ...] [--out DIR]

Only for evaluation: never train on the suites' seeds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import agent  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model", type=Path)
    ap.add_argument("--suite", action="append", help="default: v1/paper, v1/randomized, v1/current")
    ap.add_argument("--out", type=Path, help="write the result documents here")
    ap.add_argument("--episodes", type=int)
    args = ap.parse_args(argv)
    from underwater_arm.benchmark.runner import run_suite

    pol = agent.TrainedPolicy.load(args.model)
    summary = {}
    for suite in args.suite or ["v1/paper", "v1/randomized", "v1/current"]:
        res = run_suite(pol, suite, episodes=args.episodes, out=args.out, name=pol.name, plots=False, progress=False)
        agg = res["aggregate"] if "aggregate" in res else res
        summary[suite] = {"score": res["score"], "failures": agg.get("failures", res.get("failures")),
                          "mean_rms_error": agg.get("mean_rms_error", agg.get("rms_error"))}
        print(f"{args.model} on {suite}: score {res['score']:.5g}, failures {summary[suite]['failures']}", flush=True)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
