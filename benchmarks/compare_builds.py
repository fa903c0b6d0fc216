"""Two builds of the batched analysis side by side: ns per row of each, in separate processes.

Each build is a directory holding a built ``_core.abi3.so`` (for example a copy of
``python/underwater_arm`` made after ``maturin develop --release``, before a change and after
it). For each round and each thread count, each build runs in a process of its own (so that
neither's rayon pool spins beside the other's), alternating, and times ``inverse_dynamics``,
``forward_dynamics``, ``mass_matrix`` and ``torque_breakdown`` on the same 10⁴ random rows
(best and median of ``--calls`` calls). Record the load average: figures are only comparable
on an idle machine (load < 0.5).

Usage: python benchmarks/compare_builds.py DIR_BEFORE DIR_AFTER [--rounds 3] [--threads 1 2]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time

import numpy as np


def worker(build: str, rows: int, calls: int) -> dict:
    spec = importlib.util.spec_from_file_location("build._core", os.path.join(build, "_core.abi3.so"))
    core = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(core)
    arm = core.ArmModel.paper()
    n = arm.dof
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, (rows, n))
    v = rng.uniform(-1.0, 1.0, (rows, n))
    a = rng.uniform(-2.0, 2.0, (rows, n))
    cases = {
        "inverse_dynamics": lambda: arm.inverse_dynamics(q, v, a),
        "forward_dynamics": lambda: arm.forward_dynamics(q, v, a),
        "mass_matrix": lambda: arm.mass_matrix(q),
        "torque_breakdown": lambda: arm.torque_breakdown(q, v, a),
    }
    out = {}
    for name, f in cases.items():
        times = []
        for _ in range(calls):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        out[name] = (min(times) / rows * 1e9, float(np.median(times)) / rows * 1e9)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("builds", nargs="*")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rows", type=int, default=10_000)
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.rows, args.calls)))
        return
    if len(args.builds) != 2:
        ap.error("give two build directories")
    print(f"load average before = {os.getloadavg()[0]:.2f}, rows = {args.rows}, best/median of {args.calls} calls, ns per row")
    for t in args.threads:
        env = dict(os.environ, RAYON_NUM_THREADS=str(t))
        for r in range(args.rounds):
            for b in args.builds:
                cmd = [sys.executable, __file__, "--worker", b, "--rows", str(args.rows), "--calls", str(args.calls)]
                res = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout)
                cells = "  ".join(f"{k} {best:.1f}/{med:.1f}" for k, (best, med) in res.items())
                print(f"threads {t} round {r + 1} {b}: {cells}", flush=True)


if __name__ == "__main__":
    main()
