"""The Rust-batched VectorEnv: make_vec, NEXT_STEP autoreset, bit-identity with single envs
for thread counts 1 and 2, bad input, pickling and the stable-baselines3 adapter."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import underwater_arm  # noqa: F401  (registers the ids)
from underwater_arm import errors
from underwater_arm.envs import UnderwaterArmVectorEnv

# Short episodes, random trajectories, domain randomisation of every kind and noise: every
# stream is used, and the batch steps the envs' randomised models as the lanes of packs, each
# lane with its own model's constants (docs/model.md §7).
SCENARIO = dict(
    episode_duration=0.03,
    domain_randomization={"mass": (0.9, 1.1), "friction": (0.8, 1.2), "drag": (0.7, 1.3), "added_mass": (0.9, 1.1), "current": 0.1},
    observation_noise=1e-4,
)


def make_vec(num_envs: int, **kw) -> UnderwaterArmVectorEnv:
    return gym.make_vec("UnderwaterArmRandom-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", **kw)


def test_make_vec_returns_the_rust_batched_env():
    venv = gym.make_vec("UnderwaterArm-v0", num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(venv, UnderwaterArmVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (4, 42) and venv.action_space.shape == (4, 6)
    assert venv.single_observation_space.shape == (42,)
    assert venv.episode_steps == 10_000
    obs, info = venv.reset(seed=0)
    assert obs.shape == (4, 42) and venv.observation_space.contains(obs)
    obs, r, te, tr, info = venv.step(venv.action_space.sample())
    assert obs.shape == (4, 42) and r.shape == (4,) and te.dtype == bool and tr.dtype == bool
    assert info["tau"].shape == (4, 6) and info["_tau"].all()
    np.testing.assert_array_equal(r, 1.0 / (1.0 - info["reward_tracking"] - info["reward_effort"]))
    assert np.all((r > 0) & (r <= 1))


def _singles_next_step(num_envs: int, seed: int, actions: np.ndarray, **kw):
    """N single envs (gym.make, seeds seed + i) driven with NEXT_STEP autoreset by hand."""
    envs = [gym.make("UnderwaterArmRandom-v0", **kw) for _ in range(num_envs)]
    first = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    pending = [False] * num_envs
    steps = []
    for a in actions:
        row = []
        for i, e in enumerate(envs):
            if pending[i]:
                obs, _ = e.reset()
                row.append((obs, 0.0, False, False, None))
                pending[i] = False
            else:
                obs, r, te, tr, info = e.step(a[i])
                pending[i] = te or tr
                row.append((obs, r, te, tr, info))
        steps.append(row)
    return np.array(first), steps


# One model for every env (no domain randomisation): the batch steps them as packs of SIMD lanes
# (docs/model.md §7); frame skip 2 and the hydrodynamic info, so that every part of a pack step
# is compared; torques large enough to saturate.
SHARED = dict(episode_duration=0.06, observation_noise=1e-4, frame_skip=2, hydrodynamic_info=True)


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("scenario", [SCENARIO, SHARED], ids=["randomized", "shared-model"])
def test_batched_equals_single_envs_bit_for_bit(threads, scenario, simd):
    n, steps = 7, 80
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 6))
    first, expected = _singles_next_step(n, 10, actions, **scenario)
    venv = make_vec(n, num_threads=threads, **scenario)
    assert venv.num_threads == threads
    obs, _ = venv.reset(seed=10)
    np.testing.assert_array_equal(obs, first)
    resets = 0
    for k in range(steps):
        obs, r, te, tr, info = venv.step(actions[k])
        for i in range(n):
            e_obs, e_r, e_te, e_tr, e_info = expected[k][i]
            assert np.array_equal(obs[i], e_obs), (k, i)
            assert r[i] == e_r and te[i] == e_te and tr[i] == e_tr
            # No key at all when every env autoresets on this step (as SyncVectorEnv).
            assert info.get("_tracking_error", np.zeros(n, bool))[i] == (e_info is not None)
            if e_info is None:
                resets += 1
            else:
                for key, v in e_info.items():
                    assert np.array_equal(info[key][i], v), key
    assert resets >= 2 * n, "the episodes of 30 steps autoreset at least twice"


def test_simd_mode_is_checked_and_reported():
    before = underwater_arm.simd_mode()
    assert before in ("off", "lanes", "avx2", "avx512")
    with pytest.raises(errors.InvalidParameterError, match="mode"):
        underwater_arm.simd_mode("fast")
    with pytest.raises(errors.InputTypeError, match="mode"):
        underwater_arm.simd_mode(5)
    assert underwater_arm.simd_mode() == before
    assert underwater_arm.simd_mode("off") == "off"
    assert underwater_arm.simd_mode("lanes") == "lanes"
    # The wider modes fall back where the CPU lacks them, and report what is in force.
    assert underwater_arm.simd_mode("avx2") in ("avx2", "lanes")
    assert underwater_arm.simd_mode("avx512") in ("avx512", "avx2", "lanes")
    underwater_arm.simd_mode(before)


def test_thread_count_does_not_change_results():
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 16, 6)).astype(np.float32)
    out = []
    for threads in (1, 2):
        venv = make_vec(16, num_threads=threads, **SCENARIO)
        obs, _ = venv.reset(seed=3)
        trace = [obs]
        for a in actions:
            o, r, te, tr, info = venv.step(a)
            trace += [o, r, te, tr, info.get("hydrodynamic_torque", np.zeros((16, 6)))]
        out.append(trace)
    assert all(np.array_equal(a, b) for a, b in zip(*out, strict=True))


def test_vector_reset_seeds_and_unseeded():
    venv = make_vec(3)
    a, _ = venv.reset(seed=[5, None, 7])
    b, _ = make_vec(3).reset(seed=[5, 6, 7])
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[2], b[2])
    u1, _ = make_vec(3).reset()
    u2, _ = make_vec(3).reset()
    assert not np.array_equal(u1, u2), "unseeded batches draw OS entropy"
    assert len({tuple(r[:6]) for r in u1}) == 3, "each env has its own stream"


def test_vector_bad_input():
    venv = make_vec(2)
    with pytest.raises(errors.StateError):
        venv.step(np.zeros((2, 6)))
    venv.reset(seed=0)
    with pytest.raises(errors.InputError):
        venv.step(np.zeros((3, 6)))
    with pytest.raises(errors.InputError):
        venv.step(np.zeros(12))
    with pytest.raises(errors.NonFiniteError):
        venv.step(np.array([[0.0] * 6, [0, 0, 0, np.nan, 0, 0]]))
    with pytest.raises(errors.InputError):
        venv.step(np.zeros((2, 6), dtype=complex))
    with pytest.raises(errors.InputError):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(errors.InputError):
        venv.reset(seed=-1)
    with pytest.raises(TypeError):
        make_vec(2, frameskip=3)
    for kw in ({"num_envs": 0}, {"num_threads": 0}, {"render_mode": "rgb_array"}, {"frame_skip": 0}):
        with pytest.raises(errors.InputError):
            UnderwaterArmVectorEnv(**{"num_envs": 2, **kw})


def test_vector_pickle_round_trip():
    venv = make_vec(3, **SCENARIO)
    clone = pickle.loads(pickle.dumps(venv))
    a = np.random.default_rng(2).uniform(-1, 1, (3, 6))
    o1, _ = venv.reset(seed=1)
    o2, _ = clone.reset(seed=1)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(venv.step(a)[0], clone.step(a)[0])


def test_sb3_adapter_same_step_autoreset():
    from underwater_arm.envs.sb3 import UnderwaterArmSB3VecEnv

    n, steps = 3, 70
    actions = np.random.default_rng(4).uniform(-1, 1, (steps, n, 6)).astype(np.float32)
    # Reference: the Gymnasium NEXT_STEP batch; SB3 sees each reset one step earlier.
    ref = make_vec(n, **SCENARIO)
    ref.reset(seed=20)
    sb3 = UnderwaterArmSB3VecEnv(make_vec(n, **SCENARIO), info_keys="all")
    sb3.seed(20)
    sb3.reset()
    k_ref = 0
    for k in range(steps):
        obs, rew, dones, infos = sb3.step(actions[k])
        assert obs.shape == (n, 42) and rew.dtype == np.float32 and len(infos) == n
        r_obs, r_rew, r_te, r_tr, _ = ref.step(actions[k])
        np.testing.assert_array_equal(rew, r_rew.astype(np.float32))
        for i in range(n):
            assert set(infos[i]) >= {"tau", "tracking_error", "TimeLimit.truncated"}
            if dones[i]:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], r_obs[i])
                assert infos[i]["TimeLimit.truncated"] == bool(r_tr[i] and not r_te[i])
            else:
                np.testing.assert_array_equal(obs[i], r_obs[i])
        if dones.any():
            # The reference resets on its next step: feed it the same actions and compare.
            r_obs2, r_rew2, *_ = ref.step(np.zeros((n, 6)))
            np.testing.assert_array_equal(obs[dones], r_obs2[dones])
            k_ref += 1
            break
    assert k_ref == 1, "an episode of 30 steps ended within 70 steps"


def test_hydrodynamic_info_is_opt_in():
    venv = make_vec(2)
    venv.reset(seed=0)
    info = venv.step(np.zeros((2, 6)))[4]
    assert "hydrodynamic_torque" not in info and "tau" in info
    venv = make_vec(2, hydrodynamic_info=True)
    venv.reset(seed=0)
    info = venv.step(np.zeros((2, 6)))[4]
    assert info["hydrodynamic_torque"].shape == (2, 6) and info["_hydrodynamic_torque"].all()
    env = gym.make("UnderwaterArm-v0")
    env.reset(seed=0)
    assert "hydrodynamic_torque" not in env.step(np.zeros(6))[4]
    with pytest.raises(errors.InvalidParameterError):
        make_vec(2, hydrodynamic_info="no")

def _assert_same_info(a, b, where):
    assert set(a) == set(b), (where, sorted(set(a) ^ set(b)))
    for k in a:
        if isinstance(a[k], dict):
            _assert_same_info(a[k], b[k], (where, k))
        elif a[k].dtype == object:
            for x, y in zip(a[k], b[k], strict=True):
                assert (x is None and y is None) or np.array_equal(x, y), (where, k)
        else:
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), (where, k)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_autoreset_modes_match_sync_vector_env_bit_for_bit(mode):
    n, steps = 4, 70
    kw = dict(SCENARIO, max_episode_steps=None)
    kw.pop("max_episode_steps")
    # Different episode lengths: env 0..3 end at different steps (random policies, DR).
    actions = np.random.default_rng(5).uniform(-1, 1, (steps, n, 6))
    sync = gym.make_vec("UnderwaterArmRandom-v0", num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kw)
    rust = gym.make_vec("UnderwaterArmRandom-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, **kw)
    assert rust.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == mode
    o1, i1 = sync.reset(seed=21)
    o2, i2 = rust.reset(seed=21)
    assert np.array_equal(o1, o2) and i1 == i2 == {}
    seen_final = 0
    for k in range(steps):
        o1, r1, t1, u1, i1 = sync.step(actions[k])
        o2, r2, t2, u2, i2 = rust.step(actions[k])
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2), k
        assert np.array_equal(t1, t2) and np.array_equal(u1, u2), k
        _assert_same_info(i1, i2, k)
        seen_final += "final_obs" in i2
        if mode == AutoresetMode.DISABLED and (t1 | u1).any():
            mask = t1 | u1
            o1, i1 = sync.reset(options={"reset_mask": mask})
            o2, i2 = rust.reset(options={"reset_mask": mask})
            assert np.array_equal(o1, o2) and i1 == i2 == {}
    if mode == AutoresetMode.SAME_STEP:
        assert seen_final >= 2
    sync.close()
    rust.close()


def test_disabled_autoreset_refuses_stepping_an_ended_env():
    venv = make_vec(2, autoreset_mode="Disabled", episode_duration=0.002)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 6)))
    _, _, _, tr, _ = venv.step(np.zeros((2, 6)))
    assert tr.all()
    with pytest.raises(errors.StateError, match="env 0"):
        venv.step(np.zeros((2, 6)))
    with pytest.raises(errors.InvalidParameterError, match="autoreset_mode"):
        make_vec(2, autoreset_mode="sometimes")


def test_info_is_empty_when_every_env_autoresets_like_sync():
    kw = dict(episode_duration=0.003)
    sync = gym.make_vec("UnderwaterArm-v0", num_envs=3, vectorization_mode="sync", **kw)
    rust = gym.make_vec("UnderwaterArm-v0", num_envs=3, vectorization_mode="vector_entry_point", **kw)
    sync.reset(seed=1)
    rust.reset(seed=1)
    z = np.zeros((3, 6))
    for k in range(8):
        i1, i2 = sync.step(z)[4], rust.step(z)[4]
        _assert_same_info(i1, i2, k)
        if k == 3:
            assert i1 == {} and i2 == {}, "every env resets on step 4"


def test_copy_false_reuses_the_output_arrays_with_the_same_results():
    acts = np.random.default_rng(3).uniform(-1, 1, (40, 3, 6))
    a, b = make_vec(3, **SCENARIO), make_vec(3, copy=False, **SCENARIO)
    a.reset(seed=2)
    b.reset(seed=2)
    first = None
    for k, x in enumerate(acts):
        o1, r1, t1, u1, i1 = a.step(x)
        o2, r2, t2, u2, i2 = b.step(x)
        first = o2 if first is None else first
        assert o2 is first, "copy=False writes into the same array"
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(t1 | u1, t2 | u2)
        assert set(i1) == set(i2) and all(np.array_equal(i1[key], i2[key]) for key in i1), k
    with pytest.raises(errors.InvalidParameterError):
        make_vec(2, copy="no")
