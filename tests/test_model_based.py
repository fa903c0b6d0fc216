"""Model-based controllers on the identified model: computed torque and iLQR-MPC.

They act on the env's observation like P1–P3 (same contract and errors), their fast path is
the Gymnasium predict loop bit for bit, and the identified model's derivatives they use are
exact (checked against central finite differences of the identified model). Solve time is a
benchmark (benchmarks/model_based_solve_time.py), never asserted here."""

from __future__ import annotations

import os

import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm import _core
from underwater_arm.errors import ConfigError, NonFiniteError, ShapeError
from underwater_arm.policies import MPC, ComputedTorque

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
POLICIES = (ComputedTorque, MPC)


@pytest.fixture(scope="module")
def ident():
    return _core.IdentifiedModel.load(os.path.join(ROOT, "baselines", "p3_identified_model.toml"))


def _obs(k: int) -> np.ndarray:
    rng = np.random.default_rng(k)
    q = np.deg2rad([0, 30, -60, -60, -90, 0]) + rng.normal(0, 0.05, 6)
    v = rng.normal(0, 0.3, 6)
    qd, vd, ad = q + rng.normal(0, 1e-3, 6), v + rng.normal(0, 1e-2, 6), rng.normal(0, 0.5, 6)
    return np.concatenate([q, v, qd - q, vd - v, qd, vd, ad])


@pytest.mark.parametrize("P", POLICIES)
def test_act_on_observations_with_the_controller_contract(P, ident):
    pol = P(identified_model=ident)
    a = pol.predict(_obs(0))[0]
    assert a.shape == (6,) and a.dtype == np.float64 and np.all(np.abs(a) <= 1)
    with pytest.raises(ShapeError):
        pol.predict(np.zeros(41))
    bad = _obs(1)
    bad[9] = np.nan
    with pytest.raises(NonFiniteError):
        pol.predict(bad)
    huge = _obs(1)
    huge[20] = 1e300
    with pytest.raises(ValueError):
        pol.predict(huge)
    # Invalid input leaves the state unchanged: the next action equals a twin's that never saw it.
    twin = P(identified_model=ident)
    twin.predict(_obs(0))
    np.testing.assert_array_equal(pol.predict(_obs(2))[0], twin.predict(_obs(2))[0])
    # Extra (preview) entries are ignored, as for P1–P3.
    a1 = P(identified_model=ident).predict(_obs(3))[0]
    a2 = P(identified_model=ident).predict(np.concatenate([_obs(3), np.ones(12)]))[0]
    np.testing.assert_array_equal(a1, a2)


@pytest.mark.parametrize("P", POLICIES)
def test_batches_keep_one_state_per_row(P, ident):
    obs = np.stack([_obs(k) for k in range(3)])
    single = []
    for r in range(3):
        p = P(identified_model=ident)
        p.predict(obs[r])
        single.append(p.predict(obs[r] * 1.001)[0])
    pol = P(identified_model=ident)
    pol.predict(obs)
    np.testing.assert_array_equal(pol.predict(obs * 1.001)[0], np.array(single))


@pytest.mark.parametrize("P", POLICIES)
def test_fast_path_equals_the_gymnasium_predict_loop_bit_for_bit(P, ident):
    import gymnasium as gym

    env = gym.make("UnderwaterArm-v0")
    e = ua.evaluate(P(identified_model=ident), env=env, seeds=[5], record=True, max_steps=400)[0]
    env.close()
    f = P(identified_model=ident).run_episodes([5], steps=400)[0]
    assert np.array_equal(e["errors"], f["errors"]) and np.array_equal(e["torques"], f["torques"])
    assert f["solve_time"]["steps"] == 400 and f["solve_time"]["max_s"] >= f["solve_time"]["mean_s"] > 0


def test_batched_fast_path_equals_single_runs(ident):
    pol = MPC(identified_model=ident)
    b = pol.run_episodes([3, 4], steps=300)
    s = pol.run_episodes([4], steps=300)[0]
    assert np.array_equal(b[1]["errors"], s["errors"]) and not np.array_equal(b[0]["errors"], b[1]["errors"])


def _central(f, x, h=1e-6):
    cols = []
    for c in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[c] += h
        xm[c] -= h
        cols.append((f(xp) - f(xm)) / (2 * h))
    return np.array(cols).T


def test_identified_model_derivatives_equal_central_differences(ident):
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 6)
        v = rng.choice([-1, 1], 6) * rng.uniform(0.2, 1.4, 6)  # away from the friction kink
        tau = rng.normal(0, 50, 6)
        base = (q, v, tau)
        jac = _core.identified_forward_dynamics_derivatives(ident, q, v, tau)
        for w, d in enumerate(jac):

            def f(x, w=w):
                return _core.identified_forward_dynamics(ident, *(x if i == w else y for i, y in enumerate(base)))

            num = _central(f, base[w].copy())
            assert np.max(np.abs(d - num)) <= 1e-6 * np.max(np.abs(num)), w
        a = rng.normal(0, 1, 6)
        iq, iv, ia = _core.identified_inverse_dynamics_derivatives(ident, q, v, a)
        np.testing.assert_allclose(ia, ident.mass_matrix(q), rtol=1e-12, atol=1e-12)
        for d, num in ((iq, _central(lambda x: ident.inverse_dynamics(x, v, a), q.copy())),
                       (iv, _central(lambda x: ident.inverse_dynamics(q, x, a), v.copy()))):
            assert np.max(np.abs(d - num)) <= 1e-6 * max(np.max(np.abs(num)), 1.0)
    with pytest.raises(ShapeError):
        _core.identified_forward_dynamics(ident, np.zeros(5), np.zeros(6), np.zeros(6))


def test_mpc_keeps_torques_in_the_box_on_a_far_reference(ident):
    # 0.5 rad off on every joint: the plan asks for the limits; actions saturate at ±1 exactly.
    o = _obs(0)
    o[24:30] = o[0:6] + 0.5
    o[12:18] = 0.5
    a = MPC(identified_model=ident).predict(o)[0]
    assert np.all(np.abs(a) <= 1) and np.sum(np.abs(a) == 1) >= 3


def test_gains_validation_and_files(tmp_path, ident):
    with pytest.raises(ValueError):
        MPC(gains={"horizon": 0}, identified_model=ident)
    with pytest.raises(ConfigError):
        MPC(gains={"horizon": 2.5}, identified_model=ident)
    with pytest.raises(ValueError):
        ComputedTorque(gains={"k_p": [1.0] * 5}, identified_model=ident)
    with pytest.raises(ValueError):
        _core.ModelBasedController("mpc", None, None)  # an identified model is required
    p = tmp_path / "m.toml"
    MPC(gains={"horizon": 4}, identified_model=ident).save_gains(p)
    assert MPC.from_file(p, identified_model=ident).gains["horizon"] == 4
    p.write_text('controller = "pid"\n')
    with pytest.raises(ConfigError):
        MPC.from_file(p, identified_model=ident)
    for P, name in ((ComputedTorque, "computed_torque.toml"), (MPC, "mpc.toml")):
        path = os.path.join(ROOT, "baselines", name)
        if os.path.exists(path):
            assert P.from_file(path).identified_model.name == ident.name


def test_builtin_names_and_kind():
    from underwater_arm.benchmark.loading import describe_policy, load_builtin_policy

    for spec, cls in (("computed-torque", ComputedTorque), ("mpc", MPC)):
        assert describe_policy(spec)["kind"] == "model-based"
        assert isinstance(load_builtin_policy(spec), cls)
