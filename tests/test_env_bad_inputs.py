"""Bad input to the environments: a table of inputs, one row each, with the typed exception
each must raise (naming the argument), and a Hypothesis property test that fuzzes
``env.step``/``env.reset`` (shapes, dtypes, NaN/inf, huge values): every outcome is a
documented exception or a finite result, never a crash, a hang or a non-finite return."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import underwater_arm  # noqa: F401  (registers the ids)
from underwater_arm import errors
from underwater_arm.envs import UnderwaterArmVectorEnv


def _available_gb() -> float:
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) / 1e6
    except OSError:
        pass
    return float("nan")


def _single(**kw):
    env = gym.make("UnderwaterArm-v0", **kw)
    env.reset(seed=0)
    return env


def _vec(n=2, **kw):
    v = gym.make_vec("UnderwaterArm-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)
    v.reset(seed=0)
    return v


# (id, callable, expected exception class, a word the message must contain)
CASES = [
    ("num_envs 10**6 (memory)", lambda: gym.make_vec("UnderwaterArm-v0", num_envs=10**6), errors.InvalidParameterError, "num_envs"),
    ("num_envs 2**64", lambda: gym.make_vec("UnderwaterArm-v0", num_envs=2**64), errors.InvalidParameterError, "num_envs"),
    ("num_envs 0", lambda: gym.make_vec("UnderwaterArm-v0", num_envs=0), errors.InvalidParameterError, "num_envs"),
    ("num_envs str", lambda: UnderwaterArmVectorEnv(num_envs="4"), errors.InvalidParameterError, "num_envs"),
    ("num_threads 2**64", lambda: UnderwaterArmVectorEnv(num_envs=2, num_threads=2**64), errors.InvalidParameterError, "num_threads"),
    ("seed -1", lambda: gym.make("UnderwaterArm-v0").reset(seed=-1), errors.InvalidParameterError, "seed"),
    ("seed 2**64", lambda: gym.make("UnderwaterArm-v0").reset(seed=2**64), errors.InvalidParameterError, "seed"),
    ("seed 1.5", lambda: gym.make("UnderwaterArm-v0").reset(seed=1.5), errors.InvalidParameterError, "seed"),
    ("seed str", lambda: gym.make("UnderwaterArm-v0").reset(seed="1"), errors.InvalidParameterError, "seed"),
    ("vector seed -1", lambda: _vec().reset(seed=-1), errors.InvalidParameterError, "seed"),
    ("vector seed 2**64", lambda: _vec().reset(seed=2**64), errors.InvalidParameterError, "seed"),
    ("vector seed list 2**64", lambda: _vec().reset(seed=[0, 2**64]), errors.InvalidParameterError, "seed"),
    ("vector seed list length", lambda: _vec().reset(seed=[0]), errors.ShapeError, "seed"),
    ("core seed 2**64", lambda: underwater_arm._core._Env(underwater_arm.ArmModel.paper()).reset(2**64), errors.InvalidParameterError, "seed"),
    ("core seed -3", lambda: underwater_arm._core._Env(underwater_arm.ArmModel.paper()).reset(-3), errors.InvalidParameterError, "seed"),
    ("fast path seeds", lambda: underwater_arm.policies.PID.paper().run_episodes([-1], steps=2), errors.InvalidParameterError, "seeds[0]"),
    ("reset_done shape", lambda: _vec().reset_done(np.zeros((3, 42))), errors.InvalidParameterError, "shape (2, 42)"),
    ("reset_done dtype", lambda: _vec().reset_done(np.zeros((2, 42), np.float32)), errors.InvalidParameterError, "float64"),
    ("reset_done list", lambda: _vec().reset_done([[0.0] * 42] * 2), errors.InvalidParameterError, "obs"),
    ("reset_done non-contiguous", lambda: _vec().reset_done(np.zeros((2, 84))[:, ::2]), errors.InvalidParameterError, "C-contiguous"),
    ("episode_duration 1e9", lambda: gym.make("UnderwaterArm-v0", episode_duration=1e9), errors.InvalidParameterError, "at most"),
    ("episode_duration 1e-9", lambda: gym.make("UnderwaterArm-v0", episode_duration=1e-9), errors.InvalidParameterError, "at least one control period"),
    ("episode_duration nan", lambda: gym.make("UnderwaterArm-v0", episode_duration=float("nan")), errors.InvalidParameterError, "episode_duration"),
    ("disturbance_scale 1e300", lambda: gym.make("UnderwaterArm-v0", disturbance_scale=1e300), errors.InvalidParameterError, "disturbance_scale"),
    ("disturbance_scale inf", lambda: gym.make("UnderwaterArm-v0", disturbance_scale=float("inf")), errors.InvalidParameterError, "disturbance_scale"),
    ("disturbance_scale nan per joint", lambda: gym.make("UnderwaterArm-v0", disturbance_scale=[1.0, 2, 3, 4, 5, float("nan")]), errors.InputError, "disturbance_scale"),
    ("disturbance_scale 1e300 ou", lambda: gym.make("UnderwaterArm-v0", disturbance="ou", disturbance_scale=1e300), errors.InvalidParameterError, "disturbance_scale"),
    ("action nan", lambda: _single().step(np.array([0, 0, np.nan, 0, 0, 0.0])), errors.NonFiniteError, "action"),
    ("action length", lambda: _single().step(np.zeros(5)), errors.ShapeError, "action"),
    ("action complex", lambda: _single().step(np.zeros(6, complex)), errors.InvalidParameterError, "action"),
    ("actions shape", lambda: _vec().step(np.zeros((3, 6))), errors.InputError, "actions"),
    ("actions inf", lambda: _vec().step(np.full((2, 6), np.inf)), errors.NonFiniteError, "actions"),
    ("step before reset", lambda: gym.make("UnderwaterArm-v0").unwrapped.step(np.zeros(6)), errors.StateError, "reset"),
    ("autoreset_mode", lambda: UnderwaterArmVectorEnv(num_envs=2, autoreset_mode="sometimes"), errors.InvalidParameterError, "autoreset_mode"),
    ("reset_mask dtype", lambda: _vec().reset(options={"reset_mask": np.ones(2, int)}), errors.InvalidParameterError, "reset_mask"),
    ("state junk", lambda: _single().unwrapped.set_state({"core": b"\x00" * 12}), errors.InvalidParameterError, "state"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_a_typed_error_naming_it(case):
    name, fn, exc, word = case
    if name.startswith("num_envs 10**6") and _available_gb() > 30:
        pytest.skip("this machine has the memory for 10⁶ envs")
    with pytest.raises(exc) as info:
        fn()
    assert word in str(info.value), str(info.value)


_ENV = None
_VEC = None


def _env():
    global _ENV
    if _ENV is None:
        _ENV = gym.make("UnderwaterArm-v0", episode_duration=0.05).unwrapped
        _ENV.reset(seed=0)
    return _ENV


def _venv():
    global _VEC
    if _VEC is None:
        _VEC = gym.make_vec("UnderwaterArm-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_duration=0.05)
        _VEC.reset(seed=0)
    return _VEC


_floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.sampled_from([0.0, 1.0, -1.0, 1e300, -1e300, 5e-324]))
_dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.bool_, np.complex128, np.uint64, object])


@st.composite
def _arrays(draw, shapes):
    shape = draw(shapes)
    dtype = draw(_dtypes)
    n = int(np.prod(shape)) if shape else 1
    vals = draw(st.lists(_floats, min_size=n, max_size=n))
    with np.errstate(all="ignore"):
        if dtype is object:
            return np.array(vals, dtype=object).reshape(shape)
        if np.issubdtype(dtype, np.integer) or dtype is np.bool_:
            vals = [0 if not np.isfinite(v) else max(min(v, 100), -100) for v in vals]
        return np.asarray(vals).astype(dtype).reshape(shape)


ALLOWED = (errors.UnderwaterArmError, TypeError)


def _check_step(out, n_envs=None):
    obs, r, te, tr, info = out
    assert np.all(np.isfinite(obs))
    r = np.asarray(r, dtype=float)
    assert np.all(np.isfinite(r)) and np.all((r >= 0) & (r <= 1))
    for k, v in info.items():
        if not k.startswith("_"):
            assert np.all(np.isfinite(np.asarray(v, dtype=float))), k


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_arrays(st.sampled_from([(6,), (5,), (7,), (), (1, 6), (6, 1), (0,), (2, 3)])))
def test_single_step_fuzz_gives_typed_error_or_finite_result(a):
    env = _env()
    try:
        out = env.step(a)
    except errors.StateError:
        env.reset(seed=1)
        return
    except ALLOWED:
        return
    _check_step(out)
    if out[2] or out[3]:
        env.reset(seed=1)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_arrays(st.sampled_from([(2, 6), (1, 6), (3, 6), (12,), (2, 6, 1), (6, 2), ()])))
def test_vector_step_fuzz_gives_typed_error_or_finite_result(a):
    try:
        out = _venv().step(a)
    except ALLOWED:
        return
    _check_step(out)


@settings(max_examples=100, deadline=None)
@given(seed=st.one_of(st.none(), st.integers(min_value=-(2**70), max_value=2**70), st.floats(), st.text(max_size=3),
                      st.booleans(), st.just(np.int64(5)), st.just(np.uint64(2**63))))
def test_reset_fuzz_gives_typed_error_or_a_valid_observation(seed):
    env = _env()
    try:
        obs, info = env.reset(seed=seed)
    except errors.InvalidParameterError as e:
        assert "seed" in str(e)
        return
    assert np.all(np.isfinite(obs)) and info == {}
