"""The benchmark: versioned evaluation protocol, scored runs, leaderboard (docs/benchmark.md,
docs/leaderboard.md).

>>> from underwater_arm.benchmark import run_suite          # doctest: +SKIP
>>> from underwater_arm.policies import PID                 # doctest: +SKIP
>>> result = run_suite(PID.paper(), "v1/paper", out="results")   # doctest: +SKIP
>>> result["score"]                                          # doctest: +SKIP

Protocol v1: suites ``v1/paper``, ``v1/randomized``, ``v1/current`` (frozen JSON files in
``suites/v1``), metrics in :mod:`.metrics`, primary score
:func:`~.metrics.primary_score` (1000 · CVaR_0.2 of the per-episode RMS tracking error, mrad,
a failure counting as π rad; lower is better).
"""

from __future__ import annotations

from .metrics import CVAR_ALPHA, FAILURE_ERROR, aggregate, chattering_index, cvar, episode_metrics, primary_score
from .results import atomic_write_bytes, atomic_write_json, atomic_write_text
from .runner import build_result, comparable, run_episodes, run_suite, write_result
from .suites import RESERVED_SEEDS, Episode, Suite, available_suites, env_kwargs, is_reserved_seed, load_suite

#: The current protocol version.
PROTOCOL = "v1"

__all__ = [
    "CVAR_ALPHA", "FAILURE_ERROR", "PROTOCOL", "RESERVED_SEEDS", "Episode", "Suite", "aggregate",
    "atomic_write_bytes", "atomic_write_json", "atomic_write_text", "available_suites", "build_result",
    "chattering_index", "comparable", "cvar", "env_kwargs", "episode_metrics", "is_reserved_seed",
    "load_suite", "primary_score", "run_episodes", "run_suite", "write_result",
]
