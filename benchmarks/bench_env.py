"""Speed of the UnderwaterArm environments against Gymnasium's MuJoCo Reacher-v5, in one run.
Pre-generated actions for every env; best of ``--repeats`` timings.

- single: ``gymnasium.make("UnderwaterArm-v0")`` vs ``gymnasium.make("Reacher-v5")`` steps/s
  (target ≥ 10×);
- batched: env-steps/s of the Rust-batched VectorEnv at N = 256 on all cores, default info, vs
  a ``SyncVectorEnv`` of 8 Reacher-v5 (target ≥ 50×);
- the CPU time per env-step of the batch split into physics, observation/reward, the opt-in
  hydrodynamic info and the Python boundary (:func:`cpu_split`); the load average before;
- the batch with domain randomisation of every kind (packs and one env at a time, alternating, as the shared-model pair);
- thread scaling of the batch from 1 to 2 threads, their timings alternating (target ≥ 1.8×).

Usage: ``python benchmarks/bench_env.py [--steps 20000] [--out benchmarks/results]``. Prints a
table and writes ``bench_env.json`` and ``bench_env.md`` (atomically) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import underwater_arm  # noqa: F401  (registers the ids)


def _best(fn, repeats: int) -> float:
    return min(fn() for _ in range(repeats))


def single_steps_per_s(env_id: str, steps: int, repeats: int) -> float:
    env = gym.make(env_id)
    dim = env.action_space.shape[0]
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, dim)).astype(np.float32)
    env.reset(seed=0)

    def run() -> float:
        env.reset(seed=0)
        step = env.step
        t = time.perf_counter()
        for a in actions:
            _, _, te, tr, _ = step(a)
            if te or tr:
                env.reset()
        return time.perf_counter() - t

    return steps / _best(run, repeats)


def vector_steps_per_s(venv, steps: int, repeats: int, cpu: list | None = None) -> float:
    """Best env-steps/s; appends the process CPU time per env-step of the best run to ``cpu``."""
    return interleaved_steps_per_s([venv], steps, repeats, [] if cpu is None else cpu)[0]


def interleaved_steps_per_s(venvs: list, steps: int, repeats: int, cpu: list, modes: list | None = None) -> list[float]:
    """Best env-steps/s of each vector env, their runs alternating (with ``modes``, the SIMD mode
    ``modes[k]`` set before each run of ``venvs[k]``, then restored); appends each one's process
    CPU time per env-step of its best run to ``cpu``."""
    shape = venvs[0].action_space.shape
    actions = np.random.default_rng(0).uniform(-1, 1, (steps,) + shape).astype(np.float32)
    runs: list[list[tuple[float, float]]] = [[] for _ in venvs]
    before = underwater_arm.simd_mode()
    for _ in range(repeats):
        for k, venv in enumerate(venvs):
            underwater_arm.simd_mode(modes[k] if modes else before)
            venv.reset(seed=0)
            step = venv.step
            c = time.process_time()
            t = time.perf_counter()
            for a in actions:
                step(a)
            runs[k].append((time.perf_counter() - t, time.process_time() - c))
    underwater_arm.simd_mode(before)
    cpu.extend(min(rk)[1] / (steps * shape[0]) for rk in runs)
    return [steps * shape[0] / min(rk)[0] for rk in runs]


def cpu_split(num_envs: int, steps: int, repeats: int = 3) -> dict[str, float]:
    """CPU time per env-step (µs) of the batch on one thread, split by differences:

    - physics_one_env_at_a_time: ``Simulator.rollout`` of the paper scenario (the simulator step
      alone, scalar);
    - physics: the same step as the batch takes it, in packs of SIMD lanes (docs/model.md §7):
      the scalar figure minus what the lanes save in the Rust batch step (``bench_steps`` with
      ``simd_mode("off")`` minus with the default mode);
    - observation/reward: the batch stepped in Rust (``bench_steps``, no Python) minus physics;
    - info: the same with ``hydrodynamic_info=True`` minus without (the default info is copied
      inside the Rust step and counted above);
    - python_boundary: ``step()`` from Python (obs, reward, flags and the info dict as numpy
      arrays) minus the Rust-only step.
    """
    import underwater_arm as ua

    n_phys = steps * num_envs
    sim = ua.Simulator(ua.ArmModel.paper(), disturbance=ua.Disturbance.paper(),
                       temperature=ua.TemperatureSchedule.linear(15.0, 35.0, 10.0))
    q0, v0, _ = ua.FourierTrajectory.paper_tracking()(0.0)
    sim.reset(0, q0, v0)
    taus = np.random.default_rng(0).uniform(-30, 30, (min(n_phys, 200_000), 6))
    def phys_once() -> float:
        sim.reset(0, q0, v0)
        c = time.process_time()
        sim.rollout(taus)
        return (time.process_time() - c) / len(taus)

    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (num_envs, 6))
    mode = ua.simd_mode()

    def ready(**kw):
        venv = batch(num_envs, 1, **kw)
        venv.reset(seed=0)
        venv._core.bench_steps(actions, 5)
        return venv

    plain, hydro, boundary = ready(), ready(hydrodynamic_info=True), ready()

    def rust_once(venv) -> float:
        c = time.process_time()
        venv._core.bench_steps(actions, steps)
        return (time.process_time() - c) / (steps * num_envs)

    def off_once() -> float:
        ua.simd_mode("off")
        try:
            return rust_once(plain)
        finally:
            ua.simd_mode(mode)

    def py_once() -> float:
        c = time.process_time()
        for _ in range(steps):
            boundary.step(actions)
        return (time.process_time() - c) / (steps * num_envs)

    # The parts are differences of timings, so the timings alternate repeat by repeat (a pause of
    # the host then spoils one repeat of each, not one timing's every repeat); best of each.
    timings = {"physics": phys_once, "rust_off": off_once, "rust": lambda: rust_once(plain),
               "rust_hydro": lambda: rust_once(hydro), "python": py_once}
    best = {k: float("inf") for k in timings}
    for _ in range(repeats):
        for k, fn in timings.items():
            best[k] = min(best[k], fn())
    physics, rust_off, rust, rust_hydro, python = (best[k] for k in timings)
    packed = physics - (rust_off - rust)
    parts = {"physics": packed, "observation_reward": rust - packed, "info_hydrodynamic_opt_in": rust_hydro - rust,
             "python_boundary": python - rust}
    for k, v in parts.items():
        if v < 0:
            print(f"warning: the split's part {k} came out negative ({v * 1e6:.3f} µs): the machine was not steady "
                  "during the split; rerun it", file=sys.stderr)
    return {
        "physics_one_env_at_a_time": physics * 1e6,
        "physics": packed * 1e6,
        "observation_reward": (rust - packed) * 1e6,
        "info_hydrodynamic_opt_in": (rust_hydro - rust) * 1e6,
        "python_boundary": (python - rust) * 1e6,
        "total_default": python * 1e6,
    }


def batch(num_envs: int, threads: int | None, **kw):
    return gym.make_vec("UnderwaterArm-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", num_threads=threads, **kw)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=20_000, help="single-env steps per timing")
    p.add_argument("--vector-steps", type=int, default=200, help="batched steps per timing")
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = p.parse_args()

    cores = os.cpu_count() or 1
    load_before = os.getloadavg()
    print(f"Load average before the run (1, 5, 15 min): {load_before[0]:.2f}, {load_before[1]:.2f}, {load_before[2]:.2f}"
          + ("" if load_before[0] < 0.5 else "  (not idle: the figures are not comparable; the targets need < 0.5)"))
    split = cpu_split(args.num_envs, args.vector_steps, args.repeats)
    r = {}
    r["single_underwater_arm"] = single_steps_per_s("UnderwaterArm-v0", args.steps, args.repeats)
    r["single_reacher_v5"] = single_steps_per_s("Reacher-v5", args.steps, args.repeats)
    sync = gym.make_vec("Reacher-v5", num_envs=8, vectorization_mode="sync")
    r["sync_vector_8_reacher_v5"] = vector_steps_per_s(sync, max(args.vector_steps, 200), args.repeats)
    r["batched_all_cores"] = vector_steps_per_s(batch(args.num_envs, None), args.vector_steps, args.repeats)
    r["batched_all_cores_hydrodynamic_info"] = vector_steps_per_s(
        batch(args.num_envs, None, hydrodynamic_info=True), args.vector_steps, args.repeats)
    # The same batch one env at a time (no SIMD lanes), for the A/B in the same run, alternating.
    mode = underwater_arm.simd_mode()
    b = batch(args.num_envs, None)
    _, r["batched_all_cores_simd_off"] = interleaved_steps_per_s([b, b], args.vector_steps, args.repeats, [], [mode, "off"])
    # Domain randomisation of every kind: each env's model is drawn per episode, and the packs
    # read each lane's constants from its own model; against the same one env at a time.
    dr = {"mass": (0.8, 1.2), "friction": (0.8, 1.2), "drag": (0.7, 1.3), "added_mass": (0.8, 1.2), "current": 0.1}
    b = batch(args.num_envs, None, domain_randomization=dr)
    r["batched_all_cores_domain_randomized"], r["batched_all_cores_domain_randomized_simd_off"] = interleaved_steps_per_s(
        [b, b], args.vector_steps, args.repeats, [], [mode, "off"])
    # 1 and 2 threads alternate, repeat by repeat (A/B interleaved: a slow phase of the virtual
    # machine then hits both, and neither is always measured first).
    cpu: list[float] = []
    r["batched_1_thread"], r["batched_2_threads"] = interleaved_steps_per_s(
        [batch(args.num_envs, 1), batch(args.num_envs, 2)], args.vector_steps, args.repeats, cpu)
    # On a machine shared with other jobs the wall-clock scaling measures the contention; the
    # CPU time per env-step shows the parallel overhead: 2 × cpu(1) / cpu(2) is the scaling an
    # otherwise idle machine would give, if the work is balanced.
    cpu_scaling = 2.0 * cpu[0] / cpu[1]

    ratios = {
        "single_vs_reacher": (r["single_underwater_arm"] / r["single_reacher_v5"], 10.0),
        "batched_vs_sync8_reacher": (r["batched_all_cores"] / r["sync_vector_8_reacher_v5"], 50.0),
        "batched_hydrodynamic_info_vs_sync8_reacher": (
            r["batched_all_cores_hydrodynamic_info"] / r["sync_vector_8_reacher_v5"], 50.0),
        "thread_scaling_1_to_2": (r["batched_2_threads"] / r["batched_1_thread"], 1.8),
    }
    result = {
        "machine": {"cores": cores, "platform": platform.platform(), "python": platform.python_version(),
                    "gymnasium": gym.__version__, "underwater_arm": underwater_arm.__version__,
                    "simd_mode": underwater_arm.simd_mode()},
        "settings": vars(args) | {"out": str(args.out)},
        "load_average_before_after": [load_before, os.getloadavg()],
        "cpu_us_per_env_step_1_and_2_threads": [c * 1e6 for c in cpu],
        "thread_scaling_cpu_time_estimate": cpu_scaling,
        "cpu_us_per_env_step_split_1_thread": split,
        "steps_per_s": r,
        "ratios": {k: {"value": v, "target": t, "met": v >= t} for k, (v, t) in ratios.items()},
    }
    lines = [
        f"Machine: {cores} cores, {platform.platform()}, Python {platform.python_version()}, gymnasium {gym.__version__}; "
        f"SIMD mode {underwater_arm.simd_mode()}",
        "",
        "| measurement | env-steps/s |",
        "|---|---:|",
    ]
    lines += [f"| {k} | {v:,.0f} |" for k, v in r.items()]
    lines += ["", "| ratio | measured | target | met |", "|---|---:|---:|---|"]
    lines += [f"| {k} | {v:.2f}× | ≥ {t:g}× | {'yes' if v >= t else 'no'} |" for k, (v, t) in ratios.items()]
    lines += [
        "",
        f"Load average before/after (1, 5, 15 min): {load_before} / {os.getloadavg()}",
        f"CPU time per env-step, 1 / 2 threads: {cpu[0] * 1e6:.2f} / {cpu[1] * 1e6:.2f} µs; "
        f"thread scaling estimated from CPU time (idle machine): {cpu_scaling:.2f}×",
    ]
    lines += ["", f"CPU time per env-step of the batch (N = {args.num_envs}, 1 thread, default info), split (µs):", "",
              "| part | µs |", "|---|---:|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in split.items()]
    md = "\n".join(lines) + "\n"
    print(md)
    _write_atomic(args.out / "bench_env.json", json.dumps(result, indent=2) + "\n")
    _write_atomic(args.out / "bench_env.md", md)


if __name__ == "__main__":
    main()
