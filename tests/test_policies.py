"""Reference policies (docs/model.md §11) and evaluate(): the issue's acceptance (ordering on ≥ 10
seeds of the paper scenario, P3's smoother torque on joints 1–3), the fast path equal to a
predict loop bit for bit, robustness, batches, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm.errors import ConfigError, NonFiniteError, ShapeError
from underwater_arm.policies import PID, RBFSMC, ModelCompensatedRBFSMC

SEEDS = range(10)


@pytest.fixture(scope="module")
def results():
    return {name: ua.evaluate(P.paper(), seeds=SEEDS) for name, P in (("P1", PID), ("P2", RBFSMC), ("P3", ModelCompensatedRBFSMC))}


def test_ordering_p3_p2_p1_on_every_seed(results):
    for k in range(len(SEEDS)):
        r1, r2, r3 = (results[p][k] for p in ("P1", "P2", "P3"))
        assert r1["diverged"] is None and r2["diverged"] is None and r3["diverged"] is None
        assert r3["rms_error"] < r2["rms_error"] < r1["rms_error"]
        assert r3["max_error"] < r2["max_error"] < r1["max_error"]


def test_magnitudes_near_the_reference_check(results):
    # docs/model.md §11 reference check: max error P1 0.0231, P2 0.00157, P3 0.00054 rad (the paper's
    # Fig. 7: P1 0.022 rad). Same order of magnitude on every seed.
    for k in range(len(SEEDS)):
        assert 0.01 < results["P1"][k]["max_error"] < 0.04
        assert 0.0005 < results["P2"][k]["max_error"] < 0.003
        assert results["P3"][k]["max_error"] < 0.0008


def test_p3_chatters_less_than_p2_on_joints_1_to_3(results):
    for k in range(len(SEEDS)):
        assert np.all(results["P3"][k]["chattering"][:3] < results["P2"][k]["chattering"][:3])


# Scenario options of the envs: the fast path runs every one of them (one episode engine).
SCENARIOS = [
    {},
    {"trajectory": "random", "domain_randomization": {"mass": (0.9, 1.1), "friction": (0.8, 1.2), "drag": (0.8, 1.2),
                                                      "added_mass": (0.9, 1.1), "current": 0.1},
     "observation_noise": 1e-4, "preview": 3, "frame_skip": 2},
    {"disturbance": "ou", "disturbance_scale": 2.0, "temperature": 30.0, "preview": 2, "preview_interval": 0.05},
]


def _predict_loop(pol, env, seed, steps):
    """The plain Gymnasium predict loop (what any user writes), recording info."""
    obs, _ = env.reset(seed=seed)
    pol.reset()
    errs, taus, acts = [], [], []
    for k in range(steps):
        a, _ = pol.predict(obs, episode_start=np.array([k == 0]))
        obs, _, term, trunc, info = env.step(a)
        errs.append(info["tracking_error"])
        taus.append(info["tau"])
        acts.append(a)
        if term or trunc:
            break
    return np.array(errs), np.array(taus), np.array(acts)


@pytest.mark.parametrize("scenario", range(len(SCENARIOS)))
def test_fast_path_equals_gymnasium_predict_loop_bit_for_bit(scenario):
    import gymnasium as gym

    kw = SCENARIOS[scenario]
    fs = kw.get("frame_skip", 1)
    steps = 600 // fs
    for P in (PID, RBFSMC, ModelCompensatedRBFSMC):
        pol = P(gains={"dt": 1e-3 * fs})
        fast = pol.run_episodes([7], steps=steps, **kw)[0]
        env = gym.make("UnderwaterArm-v0", **kw)
        e, t, a = _predict_loop(P(gains={"dt": 1e-3 * fs}), env, 7, steps)
        env.close()
        assert fast["steps"] == steps == len(e) and fast["truncated"] and not fast["terminated"]
        assert np.array_equal(fast["errors"], e), (P, kw)
        assert np.array_equal(fast["torques"], t), (P, kw)
        assert np.array_equal(fast["actions"], a), (P, kw)
        fresh = P(gains={"dt": 1e-3 * fs})
        slow = ua.evaluate(lambda o: fresh(o), seeds=[7], steps=steps, record=True, **kw)[0]
        assert np.array_equal(slow["errors"], fast["errors"]) and slow["max_error"] == fast["max_error"]


def test_fast_path_reproduces_the_leaderboard_episodes():
    # The classical entries of v1/paper were scored through the env (the paper policies,
    # `uwarm evaluate --policy pid` etc.); the fast path on the same episodes gives the same
    # per-episode metrics exactly.
    import json
    import pathlib

    from underwater_arm.benchmark import metrics as bm

    root = pathlib.Path(__file__).resolve().parent.parent / "leaderboard" / "results"
    lim = ua.ArmModel.paper().torque_limits
    for entry, P in (("P1-double-loop-PID", PID), ("P2-RBF-adaptive-sliding-mode", RBFSMC),
                     ("P3-RBF-SMC-identified-model", ModelCompensatedRBFSMC)):
        res = json.loads((root / f"{entry}_v1_paper.json").read_text())
        eps = [e for e in res["episodes"] if e["seed"] is not None][:2]
        fast = P.paper().run_episodes([e["seed"] for e in eps])
        for e, f in zip(eps, fast):
            m = bm.episode_metrics(f["errors"], f["torques"], lim, terminated=f["terminated"], truncated=f["truncated"])
            assert f["steps"] == e["steps"]
            for key in ("rms_error", "max_error", "rms_error_per_joint", "chattering_index", "rms_torque"):
                assert m[key] == e[key], (entry, key)


def test_parallel_batch_equals_single_episodes():
    pol = ModelCompensatedRBFSMC.paper()
    batch = pol.run_episodes([3, 4, 5], steps=1000)
    single = pol.run_episodes([4], steps=1000)[0]
    assert np.array_equal(batch[1]["errors"], single["errors"]) and np.array_equal(batch[1]["torques"], single["torques"])
    assert not np.array_equal(batch[0]["errors"], batch[1]["errors"])
    assert ua.evaluate(pol, seeds=[4], max_steps=1000)[0]["max_error"] == single["max_error"]


def test_generic_callable_and_sb3_like_objects_are_accepted():
    pid = PID.paper()

    class SB3Like:
        def __init__(self):
            self.inner = PID.paper()

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            if episode_start is not None and episode_start[0]:
                self.inner.reset()
            return self.inner.predict(obs)[0], state

    a = ua.evaluate(pid, seeds=[1], steps=800, record=True)[0]
    b = ua.evaluate(SB3Like(), seeds=[1], steps=800, record=True)[0]
    fresh = PID.paper()
    c = ua.evaluate(lambda o: fresh(o), seeds=[1], steps=800, record=True)[0]
    assert np.array_equal(a["errors"], b["errors"]) and np.array_equal(a["errors"], c["errors"])
    with pytest.raises(TypeError):
        ua.evaluate(pid, seeds=[0], stepz=10)
    with pytest.raises(TypeError):
        ua.evaluate(object(), seeds=[0], steps=10)


class _TinyEnv:
    """A minimal Gymnasium-style env over the core simulator (paper timing), for the env loop."""

    def __init__(self, steps=300):
        self.model = ua.ArmModel.paper()
        self.traj = ua.FourierTrajectory.paper_tracking()
        self.sim = ua.Simulator(self.model, disturbance=ua.Disturbance.paper(), temperature=ua.TemperatureSchedule.linear(15, 35, 10))
        self.lim = np.asarray(self.model.torque_limits)
        self.steps = steps

    def _obs(self):
        q, v = self.sim.q, self.sim.qd
        qr, vr, ar = self.traj(self.sim.time)
        return np.concatenate([q, v, qr - q, vr - v, qr, vr, ar])

    def reset(self, seed=None):
        q, v, _ = self.traj(0.0)
        self.sim.reset(seed or 0, q, v)
        self.k = 0
        return self._obs(), {}

    def step(self, a):
        self.sim.step(np.asarray(a) * self.lim)
        self.k += 1
        o = self._obs()
        return o, 0.0, False, self.k >= self.steps, {"tau": self.sim.tau_applied, "tracking_error": o[12:18]}


def test_env_loop_matches_fast_path():
    # An independent env written over the bare simulator (reset on the trajectory, τ = a ⊙ τ_max,
    # obs at the new time) gives the fast path's episode bit for bit.
    env_r = ua.evaluate(RBFSMC.paper(), env=_TinyEnv(300), seeds=[2, 3], record=True)
    fast = RBFSMC.paper().run_episodes([2, 3], steps=300)
    for e, f in zip(env_r, fast):
        assert e["steps"] == 300
        assert np.array_equal(e["errors"], f["errors"]) and np.array_equal(e["torques"], f["torques"])
        np.testing.assert_allclose(e["chattering"], f["chattering"], rtol=1e-9)


def test_predict_on_batches_keeps_one_state_per_row():
    pol = RBFSMC.paper()
    rng = np.random.default_rng(0)
    obs = rng.normal(0, 0.1, (4, 42))
    single = []
    for r in range(4):
        p = RBFSMC.paper()
        p.predict(obs[r])
        single.append(p.predict(obs[r] * 0.5)[0])
    pol.predict(obs)
    batch, state = pol.predict(obs * 0.5)
    assert state is None and batch.shape == (4, 6)
    np.testing.assert_array_equal(batch, np.array(single))
    # episode_start resets the flagged row only.
    fresh = RBFSMC.paper().predict(obs[1] * 0.5)[0]
    out, _ = pol.predict(obs * 0.5, episode_start=np.array([False, True, False, False]))
    np.testing.assert_array_equal(out[1], fresh)


def test_bad_inputs_raise_typed_errors(tmp_path):
    pol = PID.paper()
    with pytest.raises(ShapeError):
        pol.predict(np.zeros(41))
    o = np.zeros(42)
    o[3] = np.nan
    with pytest.raises(NonFiniteError):
        pol.predict(o)
    with pytest.raises(ShapeError):
        pol.predict(np.zeros((2, 3, 42)))
    huge = np.zeros(42)
    huge[10] = 1e300
    with pytest.raises(ValueError):
        RBFSMC.paper().predict(huge)
    bad = tmp_path / "g.toml"
    bad.write_text("k_ppp = [1.0]\n")
    with pytest.raises(ConfigError):
        PID.from_file(bad)
    bad.write_text('controller = "pid"\n')
    with pytest.raises(ConfigError):
        RBFSMC.from_file(bad)
    with pytest.raises(ValueError):
        RBFSMC(gains={"phi": [0.0] * 6})


def test_gains_files_round_trip(tmp_path):
    p = tmp_path / "p2.toml"
    pol = RBFSMC(gains={"eta": [10.0] * 6})
    pol.save_gains(p)
    back = RBFSMC.from_file(p)
    assert back.gains == pol.gains and back.gains["eta"] == [10.0] * 6


@pytest.mark.parametrize("P", [PID, RBFSMC, ModelCompensatedRBFSMC])
def test_robust_on_random_trajectories_and_perturbed_models(P):
    # Random trajectories (scenario stream) and a perturbed true arm (±20 % masses, ±30 %
    # friction, C_D, C_A × 1.3): no divergence, finite bounded torques, bounded weights.
    paper = ua.ArmModel.paper()
    model = paper.scaled([1.2, 0.85, 1.15, 0.8, 1.2, 0.9], [1.3, 0.7, 1.3, 0.7, 1.3, 0.7], 1.3, 1.3)
    pol = P.paper()
    for seed in (101, 202):
        traj = ua.identification.random_tracking_trajectory(seed)
        r = pol.run_episodes([seed], model=model, trajectory=traj, steps=5000)[0]
        assert r["diverged"] is None
        assert np.all(np.isfinite(r["torques"])) and np.all(np.abs(r["torques"]) <= paper.torque_limits + 1e-9)
        assert r["max_error"] < 0.2
        assert r["max_weight"] <= 500.0


def test_wild_observations_give_bounded_actions():
    rng = np.random.default_rng(1)
    for P in (PID, RBFSMC, ModelCompensatedRBFSMC):
        pol = P.paper()
        for _ in range(300):
            a, _ = pol.predict(rng.normal(0, 1e3, 42))
            assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)
        assert pol.weight_norm <= 500.0


BASELINES = __import__("pathlib").Path(__file__).resolve().parent.parent / "baselines"


def test_tuned_baselines_load_and_keep_the_ordering():
    files = (("p1_pid.toml", PID), ("p2_rbf_smc.toml", RBFSMC), ("p3_model_compensated_rbf_smc.toml", ModelCompensatedRBFSMC))
    res = [ua.evaluate(P.from_file(BASELINES / f), seeds=SEEDS) for f, P in files]
    for k in range(len(SEEDS)):
        r1, r2, r3 = (r[k] for r in res)
        assert r3["rms_error"] < r2["rms_error"] < r1["rms_error"]
        assert r3["max_error"] < r2["max_error"] < r1["max_error"]
        assert np.all(r3["chattering"][:3] < r2["chattering"][:3])


def test_reproduce_script_writes_the_eight_figures_and_the_table(tmp_path):
    import importlib.util

    path = BASELINES.parent / "scripts" / "reproduce.py"
    spec = importlib.util.spec_from_file_location("reproduce", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path), "--seeds", "2"]) == 0
    figs = sorted(p.name for p in (tmp_path / "figures").glob("fig*.png"))
    assert [f[:4] for f in figs] == [f"fig{i}" for i in range(1, 9)]
    text = (tmp_path / "reproduction.md").read_text()
    assert "5.66 / 7.74 / 9.97 / 1.79 / 5.16 / 1.29" in text and "2 / 2" in text


def _registered_env_ids():
    """The Gymnasium ids of underwater_arm.envs (branch `envs`), or () before they exist."""
    import importlib

    try:
        envs = importlib.import_module("underwater_arm.envs")
    except ImportError:
        return ()
    if hasattr(envs, "register_envs"):
        envs.register_envs()
    return tuple(getattr(envs, "ENV_IDS", ()))


ENV_IDS = _registered_env_ids()
needs_envs = pytest.mark.skipif(not ENV_IDS, reason="underwater_arm.envs not installed yet")


@needs_envs
@pytest.mark.parametrize("env_id", ENV_IDS or ("none",))
def test_policies_are_robust_on_every_registered_scenario(env_id):
    import gymnasium as gym

    for P in (PID, RBFSMC, ModelCompensatedRBFSMC):
        env = gym.make(env_id)
        pol = P.paper()
        lim = ua.ArmModel.paper().torque_limits
        for r in ua.evaluate(pol, env=env, seeds=[0, 1], record=True, max_steps=3000):
            assert r["steps"] == 3000 and r["diverged"] is None
            assert np.all(np.isfinite(r["torques"])) and np.all(np.abs(r["torques"]) <= lim + 1e-9)
            assert np.all(np.isfinite(r["errors"])) and r["max_error"] < 0.2
        assert pol.weight_norm <= 500.0
        env.close()


@needs_envs
def test_policies_are_robust_under_domain_randomisation():
    # The env's domain randomisation (masses, friction, C_D, C_A, current) on random trajectories.
    import gymnasium as gym

    dr = {"mass": (0.8, 1.2), "friction": (0.7, 1.3), "drag": (0.7, 1.3), "added_mass": (0.7, 1.3), "current": 0.2}
    lim = ua.ArmModel.paper().torque_limits
    for P in (PID, RBFSMC, ModelCompensatedRBFSMC):
        env = gym.make("UnderwaterArmRandom-v0", domain_randomization=dr)
        pol = P.paper()
        for r in ua.evaluate(pol, env=env, seeds=[3, 4], record=True, max_steps=3000):
            assert r["steps"] == 3000 and r["diverged"] is None
            assert np.all(np.isfinite(r["torques"])) and np.all(np.abs(r["torques"]) <= lim + 1e-9)
            assert r["max_error"] < 0.2
        assert pol.weight_norm <= 500.0
        env.close()


def test_evaluate_with_a_suite_is_a_scored_run():
    # evaluate(policy, suite="v1/paper") is the scored run; its per-episode error
    # must be the same as the plain evaluate() of the suite's first seed on the paper scenario.
    r = ua.evaluate(ua.policies.PID.paper(), suite="v1/paper", episodes=1, plots=False, progress=False)
    assert r["suite"]["key"] == "v1/paper" and r["seeds"] == [900000000]
    plain = ua.evaluate(ua.policies.PID.paper(), seeds=r["seeds"])[0]
    assert r["aggregate"]["mean_max_error"] == pytest.approx(plain["max_error"], rel=1e-9)
    with pytest.raises(TypeError, match="suite"):
        ua.evaluate(ua.policies.PID.paper(), suite="v1/paper", seeds=(1, 2))
