"""State capture of running envs: pickle, deepcopy and get_state()/set_state() of the single
and the batched env continue bit-identically to the original, on a scenario that uses every
stream (random trajectories, domain randomisation, observation noise, an OU disturbance)."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import underwater_arm  # noqa: F401  (registers the ids)
from underwater_arm import errors

KW = dict(episode_duration=0.05, domain_randomization={"mass": (0.9, 1.1), "current": 0.1},
          observation_noise=1e-3, disturbance="ou")


def _trace(env, actions):
    out = []
    for a in actions:
        o, r, te, tr, info = env.step(a)
        out.append((o.copy(), r, te, tr, {k: np.copy(v) for k, v in info.items()}))
        if np.ndim(te) == 0 and (te or tr):
            o, _ = env.reset()
            out.append((o.copy(),))
    return out


def _same(t1, t2):
    assert len(t1) == len(t2)
    for a, b in zip(t1, t2, strict=True):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            if isinstance(x, dict):
                assert set(x) == set(y) and all(np.array_equal(x[k], y[k]) for k in x)
            else:
                assert np.array_equal(x, y)


@pytest.mark.parametrize("how", ["pickle", "deepcopy", "get_state"])
def test_single_env_copy_continues_bit_identically(how):
    env = gym.make("UnderwaterArmRandom-v0", **KW)
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for a in rng.uniform(-1, 1, (20, 6)):
        env.step(a)
    if how == "pickle":
        other = pickle.loads(pickle.dumps(env))
    elif how == "deepcopy":
        other = copy.deepcopy(env)
    else:
        other = gym.make("UnderwaterArmRandom-v0", **KW)
        other.reset(seed=123)  # Gymnasium's wrappers (OrderEnforcing) want a reset first
        other.unwrapped.set_state(pickle.loads(pickle.dumps(env.unwrapped.get_state())))
    assert other.unwrapped.time == env.unwrapped.time
    assert other.unwrapped.temperature == env.unwrapped.temperature
    for t in (0.0, 0.37, 4.1):
        assert all(np.array_equal(x, y) for x, y in zip(other.unwrapped.trajectory(t), env.unwrapped.trajectory(t)))
    acts = rng.uniform(-1, 1, (90, 6))  # across the episode's end (50 steps) into the next
    _same(_trace(env, acts), _trace(other, acts))


@pytest.mark.parametrize("how", ["pickle", "deepcopy", "get_state"])
def test_batched_env_copy_continues_bit_identically(how):
    def make():
        return gym.make_vec("UnderwaterArmRandom-v0", num_envs=3, vectorization_mode="vector_entry_point", **KW)

    venv = make()
    venv.reset(seed=9)
    rng = np.random.default_rng(1)
    for a in rng.uniform(-1, 1, (30, 3, 6)):
        venv.step(a)
    if how == "pickle":
        other = pickle.loads(pickle.dumps(venv))
    elif how == "deepcopy":
        other = copy.deepcopy(venv)
    else:
        other = make()
        other.set_state(venv.get_state())
    acts = rng.uniform(-1, 1, (80, 3, 6))  # across autoresets
    _same(_trace(venv, acts), _trace(other, acts))


def test_state_of_another_scenario_is_refused():
    env = gym.make("UnderwaterArm-v0")
    env.reset(seed=0)
    other = gym.make("UnderwaterArm-v0", preview=2)
    with pytest.raises(errors.InvalidParameterError, match="same arguments"):
        other.unwrapped.set_state(env.unwrapped.get_state())
    with pytest.raises(errors.InvalidParameterError):
        other.unwrapped.set_state({"core": b"junk"})
    with pytest.raises(errors.InvalidParameterError):
        other.unwrapped.set_state("state")
