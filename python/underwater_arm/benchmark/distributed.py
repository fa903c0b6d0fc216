"""Scale-out of scored runs on Ray (docs/benchmark.md, "Ray").

``run_many(["pid", "rbf-smc"], ["v1/paper", "v1/current"])`` evaluates every policy × suite,
splitting each suite into chunks of ``episodes_per_task`` episodes, one Ray task per chunk.
Without ``address`` it starts (or reuses) a local Ray instance (``ray.init()``); with an address
(``"auto"``, ``"ray://head:10001"``) it joins that cluster. Each task builds its policy from the
spec inside the worker (built-in name, PATH.onnx, or PATH.zip with ``trust_code``, see :mod:`.loading`) or receives a policy
object by value, and runs :func:`.runner.run_episodes` on its chunk; the driver puts the
episodes back in suite order and aggregates them with the same code as a local run, so the
result equals ``run_suite``'s except for the provenance block ``run``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from . import results as _results
from .runner import build_result, run_episodes, write_result
from .suites import load_suite


def _task(policy, suite_key, episode_ids, batched, make_env, trust_code=False):
    from .loading import load_policy

    pol = load_policy(policy, trust_code=trust_code)[0] if isinstance(policy, str) else policy
    suite = load_suite(suite_key).select(list(episode_ids))
    records, traces, used = run_episodes(pol, suite, batched=batched, progress=False, make_env=make_env)
    return records, traces, used


def run_many(policies: Sequence, suites: Sequence[str], *, address: str | None = None,
             episodes: int | None = None, episodes_per_task: int | None = None, batched: bool | None = None,
             out: "str | Path | None" = None, names: Sequence[str] | None = None, plots: bool = True,
             make_env: Callable | None = None, progress: bool = True, num_cpus: int | None = None,
             policy_infos: Sequence[dict] | None = None, trust_code: bool = False) -> list[dict]:
    """Results (one per policy × suite, policies outer) of every combination, computed on Ray.

    ``policies``: specs (``"pid"``, ``"rbf-smc"``, ``"rbf-smc-model"``, ``"PATH.zip"``) or policy
    objects (sent by value). ``episodes``: the first K episodes of each suite.
    ``episodes_per_task``: chunk size (default: the whole suite in one task, which keeps the
    batched env). ``names``: the result names (default: the spec, or the object's ``name``).
    ``policy_infos``: the ``policy`` blocks of the results (default ``{"spec": spec}``).
    ``trust_code``: let the workers load SB3 ``.zip`` specs (which can run code from the file).
    """
    import ray

    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    remote = ray.remote(_task)
    if names is None:
        names = [p if isinstance(p, str) else getattr(p, "name", type(p).__name__) for p in policies]
    if len(names) != len(policies):
        raise ValueError(f"names has {len(names)} items for {len(policies)} policies")
    jobs = []
    for pi, pol in enumerate(policies):
        pol_ref = pol if isinstance(pol, str) else ray.put(pol)
        for key in suites:
            full = load_suite(key)
            sel = full.select(episodes)
            ids = [e.id for e in sel.episodes]
            k = episodes_per_task or len(ids)
            chunks = [ids[i:i + k] for i in range(0, len(ids), k)]
            refs = [remote.remote(pol_ref, key, c, batched, make_env, trust_code) for c in chunks]
            jobs.append((pi, key, sel, len(full.episodes), refs))
    started = _results.utc_now()
    t0 = time.perf_counter()
    pending = [r for *_, refs in jobs for r in refs]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(pending), unit="task", desc="ray")
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        if bar is not None:
            bar.update(len(done))
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - t0
    out_results = []
    for pi, key, sel, n_full, refs in jobs:
        records, traces, used = [], {}, False
        for rec, tr, u in ray.get(refs):
            records.extend(rec)
            traces.update(tr)
            used = used or u
        order = {e.id: i for i, e in enumerate(sel.episodes)}
        records.sort(key=lambda r: order[r["id"]])
        info = (policy_infos[pi] if policy_infos is not None
                else ({"spec": policies[pi]} if isinstance(policies[pi], str) else None))
        res = build_result(str(names[pi]), sel, records, full_suite_size=n_full, policy_info=info,
                           wall_time=wall, batched=used,
                           started_at=started, executor=f"ray ({address or 'local'})")
        if out is not None:
            res = write_result(res, traces, out, plots=plots)
        out_results.append(res)
    return out_results
