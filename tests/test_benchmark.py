"""Benchmark protocol v1: metrics against closed forms, frozen suites, result files, the
runner (on a closed-form test environment, and on the real env once it is merged)."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm import benchmark as bm
from underwater_arm.benchmark import metrics as M
from underwater_arm.benchmark import results as R
from underwater_arm.benchmark import runner as RUN

TAU_MAX = np.array([300.0, 500.0, 300.0, 150.0, 100.0, 60.0])


# ---------------------------------------------------------------- metrics (closed forms)

def test_constant_error_gives_rms_equal_max_equal_constant():
    c = np.array([0.01, -0.02, 0.03, 0.0, 0.005, -0.001])
    e = np.tile(c, (500, 1))
    m = M.episode_metrics(e, np.zeros((500, 6)), TAU_MAX)
    np.testing.assert_allclose(m["rms_error_per_joint"], np.abs(c), rtol=1e-14)
    np.testing.assert_allclose(m["max_error_per_joint"], np.abs(c), rtol=0, atol=0)
    assert m["max_error"] == 0.03
    # overall RMS over all joints and steps: sqrt(mean c²)
    assert m["rms_error"] == pytest.approx(math.sqrt(np.mean(c ** 2)), rel=1e-14)
    assert m["steps"] == 500


def test_sine_error_rms_is_amplitude_over_sqrt2():
    t = np.arange(10_000) * 1e-3
    e = np.zeros((t.size, 6))
    e[:, 2] = 0.004 * np.sin(2 * np.pi * 1.0 * t)        # 10 whole periods
    m = M.episode_metrics(e, np.zeros_like(e), TAU_MAX)
    assert m["rms_error_per_joint"][2] == pytest.approx(0.004 / math.sqrt(2), rel=1e-9)
    assert m["max_error_per_joint"][2] == pytest.approx(0.004, rel=1e-6)


def test_alternating_torque_chattering_index_closed_form():
    # τ_k = A (−1)^k: Δτ = ±2A alternating, std = 2A; a constant torque has index 0;
    # a ramp τ_k = r k has constant Δτ = r, std 0.
    k = np.arange(1001)
    tau = np.zeros((k.size, 6))
    tau[:, 0] = 7.0 * (-1.0) ** k
    tau[:, 1] = 42.0
    tau[:, 2] = 0.5 * k
    ci = M.chattering_index(tau)
    assert ci[0] == pytest.approx(14.0, rel=1e-12)
    assert ci[1] == 0.0
    assert ci[2] == pytest.approx(0.0, abs=1e-12)
    m = M.episode_metrics(np.zeros_like(tau), tau, TAU_MAX)
    assert m["chattering_index_normalized"] == pytest.approx(14.0 / 300.0 / 6, rel=1e-12)
    assert m["rms_torque_per_joint"][0] == pytest.approx(7.0, rel=1e-12)
    assert m["rms_torque_per_joint"][1] == pytest.approx(42.0, rel=1e-12)


def test_two_level_torque_chattering_index():
    # Δτ takes the values {+d, −d} with one jump each way and zeros elsewhere, 3 changes of 4:
    tau = np.zeros((5, 6))
    tau[:, 3] = [0.0, 1.0, 1.0, 0.0, 0.0]      # Δ = [1, 0, −1, 0], mean 0, std = sqrt(2/4)
    assert M.chattering_index(tau)[3] == pytest.approx(math.sqrt(0.5), rel=1e-14)


def test_saturation_fraction_counts_samples_at_the_limit():
    tau = np.zeros((4, 6))
    tau[:2, 0] = TAU_MAX[0]          # 2 of 4 steps at +τ_max on joint 0
    tau[3, 5] = -TAU_MAX[5]          # 1 of 4 at −τ_max on joint 5
    tau[1, 1] = 0.999 * TAU_MAX[1]   # below the limit: not saturated
    m = M.episode_metrics(np.zeros((4, 6)), tau, TAU_MAX)
    assert m["saturation_fraction_per_joint"] == [0.5, 0.0, 0.0, 0.0, 0.0, 0.25]
    assert m["saturation_fraction"] == pytest.approx(3 / 24, rel=1e-15)


def test_cvar_of_known_lists():
    v = [1.0, 9.0, 3.0, 7.0, 5.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    assert M.cvar(v, 0.2) == 9.5                 # mean of {10, 9}
    assert M.cvar(v, 1.0) == 5.5                 # the mean
    assert M.cvar(v, 0.01) == 10.0               # the max
    assert M.cvar(v, 0.25) == 9.0                # ⌈2.5⌉ = 3 worst: {10, 9, 8}
    assert M.cvar([3.0], 0.2) == 3.0
    with pytest.raises(ValueError, match="alpha"):
        M.cvar(v, 0.0)
    with pytest.raises(ValueError, match="at least one"):
        M.cvar([], 0.2)


def _ep(rms, mx=None, terminated=False):
    return {"rms_error": rms, "max_error": mx if mx is not None else 2 * rms, "terminated": terminated,
            "rms_error_per_joint": [rms] * 6, "max_error_per_joint": [rms] * 6, "rms_torque": 1.0,
            "rms_torque_per_joint": [1.0] * 6, "chattering_index": [0.0] * 6,
            "chattering_index_normalized": 0.0, "saturation_fraction": 0.0,
            "saturation_fraction_per_joint": [0.0] * 6}


def test_primary_score_is_cvar_in_mrad_and_a_failure_counts_as_pi():
    eps = [_ep(x) for x in (0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009, 0.010)]
    assert M.primary_score(eps) == pytest.approx(9.5, rel=1e-12)      # 1000 · mean(0.010, 0.009)
    eps[0] = _ep(0.0001, terminated=True)                              # failure: counts as π rad
    agg = M.aggregate(eps)
    assert agg["failures"] == 1
    assert agg["score"] == pytest.approx(1000 * (math.pi + 0.010) / 2, rel=1e-12)
    assert agg["cvar_rms_error"] == pytest.approx((math.pi + 0.010) / 2, rel=1e-12)
    assert agg["worst_rms_error"] == 0.010
    assert agg["episodes"] == 10 and agg["cvar_alpha"] == 0.2


def test_metrics_reject_bad_input():
    with pytest.raises(ValueError, match="6 columns"):
        M.episode_metrics(np.zeros((3, 5)), np.zeros((3, 5)), TAU_MAX)
    with pytest.raises(ValueError, match="NaN"):
        M.episode_metrics(np.full((3, 6), np.nan), np.zeros((3, 6)), TAU_MAX)
    with pytest.raises(ValueError, match="same shape"):
        M.episode_metrics(np.zeros((3, 6)), np.zeros((4, 6)), TAU_MAX)


# ---------------------------------------------------------------- frozen suites

@pytest.mark.parametrize("key", ["v1/paper", "v1/randomized", "v1/current"])
def test_suite_seeds_are_reserved_unique_and_episodes_complete(key):
    s = bm.load_suite(key)
    assert s.key == key and s.env_id == "UnderwaterArm-v0"
    assert len(set(s.seeds)) == len(s.seeds) >= 10
    assert all(bm.is_reserved_seed(x) for x in s.seeds)
    for e in s.episodes:
        assert e.steps == 10_000 and e.duration == 10.0
        assert e.temperature == {"kind": "linear", "start": 15.0, "end": 35.0, "duration": 10.0}
        assert e.disturbance == {"kind": "gaussian", "sigma": [5.0, 20.0, 15.0, 10.0, 8.0, 5.0]}
        assert np.array(e.trajectory["a"]).shape == (5, 6)


def test_seed_ranges_of_different_suites_are_disjoint():
    seen = set()
    for key in bm.available_suites():
        seeds = set(bm.load_suite(key).seeds)
        assert not (seeds & seen)
        seen |= seeds


def test_paper_suite_is_the_paper_tracking_trajectory_bit_for_bit():
    ref = ua.FourierTrajectory.paper_tracking()
    for e in bm.load_suite("v1/paper").episodes:
        t = e.make_trajectory()
        assert np.array_equal(t.a, ref.a) and np.array_equal(t.b, ref.b)
        assert np.array_equal(t.q_init, ref.q_init) and t.base_frequency == ref.base_frequency
        assert e.is_nominal_model and "model" not in bm.env_kwargs(e)
    # and it is Table 2 × 2.5 deg/s (docs/model.md §9), A1 of joint 1 = 6.456 deg/s
    assert ref.a[0, 0] == pytest.approx(np.deg2rad(6.456 * 2.5), rel=1e-12)


def test_randomized_suite_trajectories_stay_in_the_documented_envelope():
    qc = np.deg2rad([0, 30, -60, -60, -90, 0])
    s = bm.load_suite("v1/randomized")
    starts = []
    for e in s.episodes[:8]:
        tr = e.make_trajectory()
        qs, qds = [], []
        for t in np.linspace(0, 10, 501):
            q, qd, _ = tr(t)
            qs.append(q)
            qds.append(qd)
        assert np.abs(np.array(qds)).max() <= 1.4 + 1e-6
        assert np.abs(np.array(qs) - qc).max() <= np.deg2rad(65) + 1e-6
        starts.append(qs[0])
        assert not e.is_nominal_model
        m = e.make_model()
        assert np.hypot(*m.current[:2]) <= 0.3 + 1e-9
        assert np.array_equal(m.torque_limits, TAU_MAX)
    # start poses differ between episodes
    assert np.ptp(np.array(starts), axis=0).min() > np.deg2rad(1)


def test_current_suite_has_a_strong_current():
    for e in bm.load_suite("v1/current").episodes:
        cur = np.array(e.make_model().current)
        assert np.linalg.norm(cur) == pytest.approx(1.0, rel=1e-5)


def test_suite_selection_and_bad_keys():
    s = bm.load_suite("v1/paper")
    assert [e.id for e in s.select(3).episodes] == ["paper-000", "paper-001", "paper-002"]
    assert [e.id for e in s.select(["paper-004"]).episodes] == ["paper-004"]
    with pytest.raises(ValueError, match="episodes must be in"):
        s.select(0)
    with pytest.raises(ValueError, match="no episode"):
        s.select(["nope"])
    with pytest.raises(ValueError, match="unknown suite"):
        bm.load_suite("v1/nope")
    with pytest.raises(ValueError, match="<version>/<name>"):
        bm.load_suite("paper")


# ---------------------------------------------------------------- result files

def test_atomic_write_leaves_existing_file_intact_when_serialisation_fails(tmp_path):
    p = tmp_path / "r.json"
    R.atomic_write_json(p, {"ok": 1})
    with pytest.raises(TypeError):
        R.atomic_write_json(p, {"bad": object()})
    with pytest.raises(ValueError):
        R.atomic_write_json(p, {"nan": float("nan")})
    assert json.loads(p.read_text()) == {"ok": 1}
    assert [x.name for x in tmp_path.iterdir()] == ["r.json"]     # no temp file left


def test_atomic_write_leaves_existing_file_intact_when_the_write_fails(tmp_path, monkeypatch):
    p = tmp_path / "r.json"
    R.atomic_write_json(p, {"ok": 1})

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        R.atomic_write_json(p, {"new": 2})
    monkeypatch.undo()
    assert json.loads(p.read_text()) == {"ok": 1}
    assert [x.name for x in tmp_path.iterdir()] == ["r.json"]


def test_machine_info_and_provenance():
    m = R.machine_info()
    assert m["cpu_count"] == os.cpu_count() and m["platform"]
    assert R.package_version() == ua.__version__
    c = R.git_commit()
    assert c is None or len(c.split("-")[0]) == 40


# ---------------------------------------------------------------- runner on a closed-form env

class LinearEnv:
    """Test double with the env's info keys: the 'error' is e_k = e_0 · ρ^k per joint with
    e_0 = 0.01·(seed mod 7 + 1) rad, the torque is the action times τ_max, and the episode is
    truncated after `steps` steps (or terminated at step `fail_at`)."""

    def __init__(self, steps=50, rho=0.9, fail_at=None):
        self.steps, self.rho, self.fail_at = steps, rho, fail_at

    def reset(self, seed=None):
        self.k = 0
        self.e0 = 0.01 * (seed % 7 + 1)
        return np.zeros(42), {}

    def step(self, a):
        a = np.asarray(a, dtype=float)
        assert a.shape == (6,)
        self.k += 1
        e = np.full(6, self.e0 * self.rho ** self.k)
        info = {"tracking_error": e, "tau": np.clip(a, -1, 1) * TAU_MAX}
        obs = np.concatenate([np.zeros(12), e, np.zeros(24)])
        term = self.fail_at is not None and self.k >= self.fail_at
        return obs, -float(e @ e), term, self.k >= self.steps, info

    def close(self):
        pass


class LinearVecEnv:
    """N LinearEnvs stepped together, with Gymnasium's NEXT_STEP autoreset."""

    def __init__(self, n, **kw):
        self.envs = [LinearEnv(**kw) for _ in range(n)]

    def reset(self, seed=None):
        out = [e.reset(seed=s) for e, s in zip(self.envs, seed)]
        return np.stack([o for o, _ in out]), {}

    def step(self, a):
        res = [e.step(x) for e, x in zip(self.envs, np.asarray(a))]
        info = {"tracking_error": np.stack([r[4]["tracking_error"] for r in res]),
                "tau": np.stack([r[4]["tau"] for r in res])}
        return (np.stack([r[0] for r in res]), np.array([r[1] for r in res]), np.array([r[2] for r in res]),
                np.array([r[3] for r in res]), info)

    def close(self):
        pass


def linear_make_env(steps=50, fail_seed=None):
    def make(env_id, kwargs, num_envs):
        assert env_id == "UnderwaterArm-v0" and "trajectory" in kwargs
        if num_envs is None:
            return LinearEnv(steps=steps)
        return LinearVecEnv(num_envs, steps=steps)
    return make


class ConstantPolicy:
    """predict → a constant normalised torque, for (7n,) or (N, 7n) observations."""

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)
        self.resets = 0

    def reset(self):
        self.resets += 1

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        return (np.broadcast_to(self.a, obs.shape[:-1] + (6,)).copy(), state)


def small_suite(n=4, steps=50):
    s = bm.load_suite("v1/paper").select(n)
    eps = tuple(bm.Episode(e.id, e.seed, e.trajectory, e.duration, steps, e.model, e.disturbance,
                           e.temperature) for e in s.episodes)
    return bm.Suite(s.version, s.name, s.description, s.env_id, eps, s.meta)


def test_runner_metrics_match_the_closed_form_of_the_test_env(tmp_path):
    suite, steps, rho = small_suite(4, 50), 50, 0.9
    a = np.array([1.0, 0.5, 0, 0, 0, -1.0])
    res = bm.run_suite(ConstantPolicy(a), suite, out=tmp_path, name="const", progress=False,
                       make_env=linear_make_env(steps), batched=False)
    k = np.arange(1, steps + 1)
    for ep in res["episodes"]:
        e0 = 0.01 * (ep["seed"] % 7 + 1)
        assert ep["rms_error"] == pytest.approx(e0 * math.sqrt(np.mean(rho ** (2 * k))), rel=1e-12)
        assert ep["max_error"] == pytest.approx(e0 * rho, rel=1e-12)
        assert ep["rms_torque_per_joint"] == pytest.approx(list(np.abs(a) * TAU_MAX), rel=1e-12)
        assert ep["saturation_fraction_per_joint"] == [1.0, 0, 0, 0, 0, 1.0]
        assert ep["chattering_index"] == [0.0] * 6
        assert ep["steps"] == steps and ep["truncated"] and not ep["terminated"]
    assert res["score"] == pytest.approx(1000 * M.cvar([e["rms_error"] for e in res["episodes"]], 0.2))
    assert res["seeds"] == suite.seeds
    assert res["suite"]["complete"] is True and res["suite"]["episodes_in_suite"] == 4
    assert res["run"]["wall_time_s"] > 0 and res["run"]["machine"]["cpu_count"] == os.cpu_count()
    # the result file and its plot beside it
    written = json.loads((tmp_path / "const_v1_paper.json").read_text())
    assert written["score"] == res["score"] and written["plots"] == ["const_v1_paper.png"]
    assert (tmp_path / "const_v1_paper.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_runner_on_part_of_a_shipped_suite_says_incomplete():
    res = bm.run_suite(ConstantPolicy(np.zeros(6)), "v1/paper", episodes=2, progress=False,
                       make_env=linear_make_env(10_000))
    assert res["suite"] == {"key": "v1/paper", "version": "v1", "name": "paper", "env_id": "UnderwaterArm-v0",
                            "episodes_in_suite": 10, "episodes_run": 2, "complete": False}
    assert [e["steps"] for e in res["episodes"]] == [10_000, 10_000]


def test_runner_batched_equals_single():
    suite = small_suite(5, 40)
    pol = ConstantPolicy(np.full(6, 0.25))
    single = bm.run_suite(pol, suite, progress=False, make_env=linear_make_env(40), batched=False)
    batch = bm.run_suite(pol, suite, progress=False, make_env=linear_make_env(40), batched=True)
    assert batch["run"]["batched"] and not single["run"]["batched"]
    assert bm.comparable(batch) == bm.comparable(single)
    assert pol.resets == 5 + 1          # one reset per single episode, one for the batch


def test_runner_counts_a_terminated_episode_as_a_failure():
    suite = small_suite(3, 30)

    def make(env_id, kwargs, num_envs):
        return LinearEnv(steps=30, fail_at=10)

    res = bm.run_suite(lambda obs: np.zeros(6), suite, progress=False, make_env=make)
    assert res["aggregate"]["failures"] == 3
    assert all(ep["terminated"] and ep["steps"] == 10 for ep in res["episodes"])
    assert res["score"] == pytest.approx(1000 * math.pi)


def test_runner_counts_a_policy_exception_as_a_failure_and_goes_on():
    suite = small_suite(2, 20)
    calls = {"n": 0}

    def flaky(obs):
        calls["n"] += 1
        if calls["n"] == 5:
            raise FloatingPointError("policy blew up")
        return np.zeros(6)

    res = bm.run_suite(flaky, suite, progress=False, make_env=linear_make_env(20))
    assert res["episodes"][0]["terminated"] and "policy blew up" in res["episodes"][0]["error"]
    assert not res["episodes"][1]["terminated"] and res["episodes"][1]["steps"] == 20


def test_runner_rejects_a_non_policy():
    with pytest.raises(TypeError, match="predict"):
        bm.run_suite(42, small_suite(1, 5), progress=False, make_env=linear_make_env(5))


# ---------------------------------------------------------------- on the real env (after the merge)

def _real_env_or_skip():
    try:
        import gymnasium as gym

        gym.spec("UnderwaterArm-v0")
        from underwater_arm import policies
    except Exception as exc:  # the env or the policies are not merged yet
        pytest.skip(f"UnderwaterArm-v0 or underwater_arm.policies missing: {exc}")
    return policies


def test_real_env_pid_on_two_paper_episodes_batched_equals_single(tmp_path):
    policies = _real_env_or_skip()
    single = bm.run_suite(policies.PID.paper(), "v1/paper", episodes=2, batched=False, progress=False,
                          name="pid")
    batch = bm.run_suite(policies.PID.paper(), "v1/paper", episodes=2, batched=True, progress=False,
                         out=tmp_path, name="pid")
    assert bm.comparable(single) == bm.comparable(batch)
    assert batch["aggregate"]["failures"] == 0
    # docs/model.md §11: P1's max error on the paper trajectory is about 0.023 rad
    assert 0.005 < batch["aggregate"]["worst_max_error"] < 0.1
    assert (tmp_path / "pid_v1_paper.png").exists()


def test_real_env_evaluate_agrees_with_run_suite_on_the_paper_scenario():
    policies = _real_env_or_skip()
    ev = getattr(ua, "evaluate", None)
    if ev is None:
        pytest.skip("underwater_arm.evaluate missing")
    seed = bm.load_suite("v1/paper").seeds[0]
    mine = bm.run_suite(policies.PID.paper(), "v1/paper", episodes=1, batched=False, progress=False)
    theirs = ev(policies.PID.paper(), seeds=(seed,))
    first = theirs[0] if isinstance(theirs, (list, tuple)) else theirs
    if not (isinstance(first, dict) and "rms_error" in first):
        pytest.skip(f"underwater_arm.evaluate returned {type(first).__name__}, not per-episode dicts")
    # the same metric from the same per-step errors: a mismatch means the two definitions differ
    # (e.g. one counts the reset observation's error as a sample)
    assert first["rms_error"] == pytest.approx(mine["episodes"][0]["rms_error"], rel=1e-6)
    assert first["max_error"] == pytest.approx(mine["episodes"][0]["max_error"], rel=1e-6)


# ---------------------------------------------------------------- Ray scale-out

@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="ray is in the test extra: pip install '.[test]'")
    import ray.cloudpickle

    import sys

    # the test doubles of this module travel to the workers by value
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_results_are_identical_to_the_local_run(local_ray):
    from underwater_arm.benchmark.distributed import run_many

    pols = [ConstantPolicy(np.full(6, 0.3)), ConstantPolicy(np.array([1.0, -1, 0.5, 0, 0, 0.2]))]
    names = ["c03", "mixed"]
    make = linear_make_env(200)
    remote = run_many(pols, ["v1/paper", "v1/current"], episodes=3, episodes_per_task=2, names=names,
                      make_env=make, progress=False)
    assert len(remote) == 4
    i = 0
    for pol, name in zip(pols, names):
        for key in ("v1/paper", "v1/current"):
            local = bm.run_suite(pol, key, episodes=3, name=name, make_env=make, progress=False)
            assert remote[i]["run"]["executor"].startswith("ray")
            assert bm.comparable(remote[i]) == bm.comparable(local)
            i += 1


def test_ray_real_env_pid_identical_to_local(local_ray, tmp_path):
    policies = _real_env_or_skip()
    from underwater_arm.benchmark.distributed import run_many

    (remote,) = run_many(["pid"], ["v1/paper"], episodes=2, episodes_per_task=1, names=["pid"],
                         policy_infos=[{"spec": "pid"}], progress=False, out=tmp_path)
    local = bm.run_suite(policies.PID.paper(), "v1/paper", episodes=2, name="pid", policy_info={"spec": "pid"},
                         progress=False)
    assert bm.comparable(remote) == bm.comparable(local)
    assert (tmp_path / "pid_v1_paper.json").exists()


# ---------------------------------------------------------------- residual action

def test_residual_combine_closed_form():
    from underwater_arm.benchmark.residual import combine

    base = np.array([0.5, -0.95, 0.0, 1.0, -1.0, 0.2])
    r = np.array([1.0, -1.0, 0.5, 1.0, 3.0, -7.0])         # the last two are clipped to ±1 first
    np.testing.assert_allclose(combine(base, r, 0.1), [0.6, -1.0, 0.05, 1.0, -0.9, 0.1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(combine(np.stack([base, base]), np.zeros((2, 6)), 0.1), np.stack([base, base]))


def test_residual_wrapper_sends_base_plus_bounded_correction():
    import gymnasium as gym

    from underwater_arm.benchmark.residual import ResidualActionWrapper, ResidualPolicy

    class Recorder(gym.Env):
        observation_space = gym.spaces.Box(-np.inf, np.inf, (42,), np.float64)
        action_space = gym.spaces.Box(-1.0, 1.0, (6,), np.float32)

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            self.k, self.sent = 0, []
            return np.full(42, 0.0), {}

        def step(self, a):
            self.sent.append(np.array(a))
            self.k += 1
            return np.full(42, float(self.k)), 0.0, False, False, {}

    class Base:
        """a_base = 0.01 · obs[0] on every joint (depends on the observation it gets)."""
        resets = 0

        def reset(self):
            Base.resets += 1

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            obs = np.asarray(obs)
            return np.repeat(0.01 * obs[..., :1], 6, axis=-1), state

    env = ResidualActionWrapper(Recorder(), Base(), bound=0.2)
    env.reset(seed=0)
    r = np.array([1, -1, 0, 0.5, -0.5, 0.25], dtype=np.float32)
    for _ in range(3):
        env.step(r)
    sent = np.array(env.unwrapped.sent)
    expected = np.array([[0.01 * k + 0.2 * x for x in r.astype(np.float64)] for k in range(3)])
    np.testing.assert_allclose(sent, expected, rtol=0, atol=1e-15)
    assert Base.resets == 1 and env.action_space.shape == (6,)
    with pytest.raises(ValueError, match="bound"):
        ResidualActionWrapper(Recorder(), Base(), bound=0.0)

    class Agent:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.broadcast_to(r, np.asarray(obs).shape[:-1] + (6,)), None

    pol = ResidualPolicy(Base(), Agent(), bound=0.2)
    obs = np.stack([np.full(42, 0.0), np.full(42, 1.0), np.full(42, 2.0)])
    a, _ = pol.predict(obs)
    np.testing.assert_allclose(a, expected, rtol=0, atol=1e-15)


def test_runner_treats_non_finite_info_as_a_failure_of_that_episode():
    class NanEnv(LinearEnv):
        def step(self, a):
            obs, r, term, trunc, info = super().step(a)
            if self.k >= 7:
                info = dict(info, tracking_error=np.full(6, np.nan))
            return obs, r, term, trunc, info

    def make(env_id, kwargs, num_envs):
        return NanEnv(steps=20)

    res = bm.run_suite(lambda obs: np.zeros(6), small_suite(1, 20), progress=False, make_env=make)
    ep = res["episodes"][0]
    assert ep["terminated"] and ep["steps"] == 6 and "non-finite" in ep["error"]
    assert res["aggregate"]["failures"] == 1


def test_runner_falls_back_to_single_envs_when_the_batched_env_fails():
    def make(env_id, kwargs, num_envs):
        if num_envs is not None:
            raise RuntimeError("no batched env here")
        return LinearEnv(steps=15)

    with pytest.warns(RuntimeWarning, match="no batched env here"):
        res = bm.run_suite(ConstantPolicy(np.zeros(6)), small_suite(3, 15), progress=True, make_env=make)
    assert [e["steps"] for e in res["episodes"]] == [15, 15, 15]


@pytest.mark.parametrize("key", ["v1/paper", "v1/randomized", "v1/current"])
def test_every_suite_episode_is_feasible_within_the_torque_limits(key):
    """The inverse dynamics of the episode's own arm along its reference, with the temperature
    drift, needs at most 75 % of τ_max on every joint (measured: ≤ 65 %, joint 2 in the 1 m/s
    current), leaving room for the disturbance (3σ = 12 % on joint 2) and feedback."""
    for e in bm.load_suite(key).episodes:
        arm, tr = e.make_model(), e.make_trajectory()
        tm = arm.torque_limits
        for t in np.linspace(0.0, e.duration, 201):
            q, qd, qdd = tr(t)
            tau = arm.inverse_dynamics(q, qd, qdd, temperature=15.0 + 20.0 * t / e.duration)
            assert np.all(np.abs(tau) <= 0.75 * tm), (e.id, t, tau / tm)


@pytest.mark.parametrize("text, expected", [
    ("P3 RBF-SMC + identified model", "P3-RBF-SMC-identified-model"),
    ("SAC (torques)_v1_current", "SAC-torques_v1_current"),
    ("../../etc/passwd", "etc-passwd"),
    ("", "policy"),
])
def test_result_file_names_are_safe(text, expected):
    assert R.safe_name(text) == expected


def test_residual_and_loading_do_not_import_each_other():
    """The residual wrapper builds its base from the built-in table, not from the loader."""
    import subprocess
    import sys

    code = ("import sys, gymnasium as gym, underwater_arm.benchmark.residual as r; "
            "env = gym.make('UnderwaterArmResidual-v0', base='pid'); "
            "print('underwater_arm.benchmark.loading' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
    import ast
    from pathlib import Path

    src = Path(bm.__file__).parent
    for mod, other in (("residual", "loading"), ("builtin", "loading"), ("builtin", "residual")):
        tree = ast.parse((src / f"{mod}.py").read_text())
        names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert other not in names, f"{mod}.py imports .{other}"
