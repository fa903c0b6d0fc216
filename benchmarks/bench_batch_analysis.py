"""Batched analysis against the per-call Python loop, measured in the same run.

For N rows of random (q, q̇, q̈ or τ) on the paper arm, each of ``inverse_dynamics``,
``mass_matrix``, ``forward_dynamics`` and ``torque_breakdown`` is timed
- as one batched call on (N, dof) arrays (Rust, GIL released, rayon over the rows), and
- as the loop ``[arm.f(q[i], ...) for i in range(N)]`` over the same rows,
and the results are checked equal bit for bit. ``--repeat`` rounds, each timing the batched
call five times (it lasts milliseconds), the same without lanes five times and the loop once,
in alternation so that all three see the host's same phases; the best of each over the rounds.

Usage: python benchmarks/bench_batch_analysis.py [--rows 10000] [--repeat 5] [--json out.json]
Target: the batch ≥ 20× the loop at N = 10⁴ (a benchmark, never a timed test). Record the
load average: figures are only comparable on an idle machine (load < 0.5).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

import underwater_arm as ua


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    arm = ua.ArmModel.paper()
    n, rows = arm.dof, args.rows
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, (rows, n))
    v = rng.uniform(-1.0, 1.0, (rows, n))
    a = rng.uniform(-2.0, 2.0, (rows, n))
    cases = {
        "inverse_dynamics": ((q, v, a), lambda *x: arm.inverse_dynamics(*x)),
        "mass_matrix": ((q,), lambda *x: arm.mass_matrix(*x)),
        "forward_dynamics": ((q, v, a), lambda *x: arm.forward_dynamics(*x)),
        "torque_breakdown": ((q, v, a), lambda *x: arm.torque_breakdown(*x)),
    }
    results = {}
    print(f"rows = {rows}, load average before = {load:.2f}, cpus = {os.cpu_count()}")
    mode = ua.simd_mode()
    print(f"SIMD mode {mode} (the 'no lanes' column: the same batch with simd_mode('off'))")
    print(f"{'function':<18} {'loop (µs/row)':>14} {'batch (µs/row)':>15} {'no lanes':>9} {'speed-up':>9}")
    for name, (xs, f) in cases.items():
        batch_out = f(*xs)
        loop_out = [f(*(x[i] for x in xs)) for i in range(rows)]
        if isinstance(batch_out, dict):
            same = all(np.array_equal(batch_out[k], np.array([o[k] for o in loop_out])) for k in batch_out)
        else:
            same = np.array_equal(batch_out, np.array(loop_out))
        assert same, f"{name}: batch differs from the loop"
        # The host's speed can change within seconds (up to 2× on the 23–24 Dec host), so the
        # loop and the batch are timed in alternation, round by round, each the best of its
        # rounds: both see the same phases. A batched call takes milliseconds, so a pause of the
        # second vCPU can spoil a few: five of them a round against one loop.
        t_batch = t_off = t_loop = float("inf")
        for _ in range(max(1, args.repeat)):
            t_batch = min(t_batch, best(lambda: f(*xs), 5))
            ua.simd_mode("off")
            t_off = min(t_off, best(lambda: f(*xs), 5))
            ua.simd_mode(mode)
            t_loop = min(t_loop, best(lambda: [f(*(x[i] for x in xs)) for i in range(rows)], 1))
        results[name] = {"loop_s": t_loop, "batch_s": t_batch, "batch_no_lanes_s": t_off, "speedup": t_loop / t_batch}
        print(f"{name:<18} {t_loop / rows * 1e6:>14.3f} {t_batch / rows * 1e6:>15.3f} {t_off / rows * 1e6:>9.3f} {t_loop / t_batch:>8.1f}×")
    meta = {"rows": rows, "load_average_before": load, "load_average_after": os.getloadavg()[0], "cpus": os.cpu_count(),
            "python": platform.python_version(), "machine": platform.machine(), "simd_mode": mode}
    if args.json:
        # Atomic: a reader never sees a half-written file.
        out = Path(args.json)
        fd, tmp = tempfile.mkstemp(dir=out.parent if str(out.parent) else ".", prefix=out.name, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump({"meta": meta, "results": results}, fh, indent=2)
        os.replace(tmp, out)


if __name__ == "__main__":
    main()
