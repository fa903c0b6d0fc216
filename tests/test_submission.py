"""Submissions are data: ONNX policies with a JSON sidecar are scored without running submitted
code; SB3 .zip files load only with trust_code; `uwarm export` turns an SB3 model (with its
VecNormalize statistics) into an ONNX policy that scores like the model; action_repeat holds
the agent's action for k env steps exactly as a hand-written loop does."""

from __future__ import annotations

import base64
import io
import json
import pickle
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from underwater_arm import cli
from underwater_arm import benchmark as bm
from underwater_arm.benchmark import export as EX
from underwater_arm.benchmark import loading
from underwater_arm.benchmark import onnx_policy as OP
from underwater_arm.benchmark.action_repeat import HeldActionPolicy

sb3 = pytest.importorskip("stable_baselines3")
gym = pytest.importorskip("gymnasium")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_benchmark import small_suite  # noqa: E402


def run_cli(args, capsys):
    try:
        rc = cli.main(args)
    except SystemExit as exc:
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def _arm_env():
    import underwater_arm  # noqa: F401

    return gym.make("UnderwaterArm-v0")


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """Tiny PPO, SAC and TD3 models on the arm env (a few training steps each), saved as SB3
    saves them, plus a PPO trained behind VecNormalize with its statistics file."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    d = tmp_path_factory.mktemp("models")
    out = {}
    for algo, kw in (("PPO", dict(n_steps=32, batch_size=16, n_epochs=1)),
                     ("SAC", dict(learning_starts=8, batch_size=8, buffer_size=100)),
                     ("TD3", dict(learning_starts=8, batch_size=8, buffer_size=100))):
        m = getattr(sb3, algo)("MlpPolicy", _arm_env(), seed=1, device="cpu",
                               policy_kwargs=dict(net_arch=[16, 16]), **kw)
        m.learn(32)
        m.save(d / f"{algo.lower()}.zip")
        out[algo] = d / f"{algo.lower()}.zip"
    venv = VecNormalize(DummyVecEnv([_arm_env]), norm_obs=True, norm_reward=True, clip_obs=5.0)
    m = sb3.PPO("MlpPolicy", venv, seed=2, device="cpu", n_steps=64, batch_size=32, n_epochs=1,
                policy_kwargs=dict(net_arch=[16, 16]))
    m.learn(64)
    m.save(d / "ppo_vn.zip")
    venv.save(d / "ppo_vn_vecnormalize.pkl")
    out["PPO_VN"] = d / "ppo_vn.zip"
    out["VN"] = d / "ppo_vn_vecnormalize.pkl"
    return out


def _budget():
    return {"env_steps": 32, "wall_time_s": 1.0, "machine": {"platform": "test", "cpu_count": 1}, "seeds": [1]}


def _obs_batch(n=64, seed=0):
    env = _arm_env()
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    return obs + 0.05 * rng.standard_normal((n, obs.size)) * np.abs(obs + 1.0)


# ---------------------------------------------------------------- export and equivalence

@pytest.mark.parametrize("algo", ["PPO", "SAC", "TD3"])
def test_weights_only_export_acts_like_the_sb3_model(models, tmp_path, algo):
    onnx_file, side = EX.export_sb3(models[algo], tmp_path / "p.onnx")
    meta = json.loads(side.read_text())
    assert meta["format"] == "uwarm-onnx-policy/1" and meta["algorithm"] == algo
    assert meta["source"]["loaded"] == "weights only" and meta["source"]["assumed"]["algorithm"] == algo
    model = getattr(sb3, algo).load(models[algo], device="cpu")
    pol = OP.OnnxPolicy(onnx_file)
    obs = _obs_batch()
    a_onnx, _ = pol.predict(obs)
    a_sb3, _ = model.predict(obs, deterministic=True)
    assert a_onnx.shape == a_sb3.shape == (64, 6)
    np.testing.assert_allclose(a_onnx, a_sb3, rtol=0, atol=1e-6)     # float32 round-off of the two GEMMs
    # the trusted export (SB3's own loader) writes the same graph behaviour
    EX.export_sb3(models[algo], tmp_path / "t.onnx", trust_code=True)
    np.testing.assert_allclose(OP.OnnxPolicy(tmp_path / "t.onnx").predict(obs)[0], a_onnx, rtol=0, atol=1e-6)


def test_vecnormalize_statistics_are_exported_and_applied_as_vecnormalize_does(models, tmp_path, capsys):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    z, vn = models["PPO_VN"], models["VN"]
    # the statistics file is a pickle: refused without --trust-code
    rc, _, err = run_cli(["export", "--policy", str(z), "--out", str(tmp_path / "p.onnx"), "--vecnormalize", str(vn)],
                         capsys)
    assert rc == 2 and "pickle" in err and "--trust-code" in err and not (tmp_path / "p.onnx").exists()
    rc, out, err = run_cli(["export", "--policy", str(z), "--out", str(tmp_path / "p.onnx"), "--vecnormalize", str(vn),
                            "--trust-code"], capsys)
    assert rc == 0, err
    assert "observation normalisation yes" in out and "no training budget" in err
    meta = json.loads((tmp_path / "p.onnx.json").read_text())
    venv = VecNormalize.load(str(vn), DummyVecEnv([_arm_env]))
    assert meta["observation_normalization"]["clip"] == 5.0
    np.testing.assert_array_equal(meta["observation_normalization"]["mean"], venv.obs_rms.mean)
    model = sb3.PPO.load(z, device="cpu")
    obs = _obs_batch()
    want, _ = model.predict(venv.normalize_obs(obs), deterministic=True)    # the hand-written reference
    got, _ = OP.OnnxPolicy(tmp_path / "p.onnx", meta["observation_normalization"]).predict(obs)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    # the same statistics as JSON in the training sidecar need no pickle and no trust
    (z.with_suffix(".json")).write_text(json.dumps({"algorithm": "PPO", "name": "PPO VN", "training_budget": _budget(),
                                                   "observation_normalization": meta["observation_normalization"]}))
    try:
        EX.export_sb3(z, tmp_path / "q.onnx")
        m2 = json.loads((tmp_path / "q.onnx.json").read_text())
        assert m2["observation_normalization"] == meta["observation_normalization"] and m2["name"] == "PPO VN"
        # and scoring the model (trusted) and its export give the same result
        suite = small_suite(2, 300)
        r_zip = bm.run_suite(loading.load_policy(str(z), trust_code=True)[0], suite, progress=False)
        r_onnx = bm.run_suite(loading.load_policy(str(tmp_path / "q.onnx"))[0], suite, progress=False)
        assert r_onnx["score"] == pytest.approx(r_zip["score"], rel=1e-6)
    finally:
        z.with_suffix(".json").unlink()


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_onnx_score_equals_the_sb3_score_on_the_paper_suite(models, tmp_path, algo):
    """The acceptance criterion on a short run of v1/paper (2 episodes, first 1000 steps)."""
    EX.export_sb3(models[algo], tmp_path / "p.onnx")
    side = tmp_path / "p.onnx.json"
    meta = json.loads(side.read_text())
    meta["training_budget"] = _budget()
    side.write_text(json.dumps(meta))
    suite = small_suite(2, 1000)
    r_sb3 = bm.run_suite(getattr(sb3, algo).load(models[algo], device="cpu"), suite, progress=False)
    pol, info = loading.load_policy(str(tmp_path / "p.onnx"))
    r_onnx = bm.run_suite(pol, suite, progress=False, policy_info=info)
    assert r_onnx["score"] == pytest.approx(r_sb3["score"], rel=1e-6)
    assert r_onnx["aggregate"]["failures"] == r_sb3["aggregate"]["failures"]
    assert r_onnx["policy"]["format"] == "onnx" and r_onnx["policy"]["action_repeat"] == 1
    assert r_onnx["policy"]["onnx_sha256"] == meta["onnx"]["sha256"]


# ---------------------------------------------------------------- no submitted code runs

class _Payload:
    """Unpickling this writes a marker file: stands for arbitrary code in a crafted model."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('code ran')",))


def _evil_zip(src: Path, dst: Path, marker: Path, in_weights: bool = False) -> Path:
    """A copy of a real SB3 model whose pickled metadata (and optionally weights) run code."""
    payload = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "data":
                d = json.loads(data)
                d["policy_class"][":serialized:"] = payload
                d["observation_space"][":serialized:"] = payload
                data = json.dumps(d).encode()
            elif item.filename == "policy.pth" and in_weights:
                data = pickle.dumps(_Payload(marker))
            zout.writestr(item, data)
    return dst


def test_a_crafted_zip_runs_no_code_unless_trusted(models, tmp_path, capsys):
    marker = tmp_path / "pwned"
    evil = _evil_zip(models["SAC"], tmp_path / "evil.zip", marker)
    # scoring refuses the .zip, saying why, in one line
    rc, _, err = run_cli(["evaluate", "--policy", str(evil), "--out", str(tmp_path / "res"), "--quiet"], capsys)
    assert rc == 2 and "refusing to load" in err and "arbitrary code" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(loading.PolicySpecError, match="trust_code=True"):
        loading.load_policy(str(evil))
    # the weights-only export reads it without running anything, and the result scores
    rc, out, err = run_cli(["export", "--policy", str(evil), "--out", str(tmp_path / "evil.onnx")], capsys)
    assert rc == 0, err
    assert not marker.exists()
    obs = _obs_batch(8)
    want, _ = sb3.SAC.load(models["SAC"], device="cpu").predict(obs, deterministic=True)
    np.testing.assert_allclose(OP.OnnxPolicy(tmp_path / "evil.onnx").predict(obs)[0], want, rtol=0, atol=1e-6)
    # weights that are a code-running pickle are refused by torch's weights-only loader
    evil2 = _evil_zip(models["SAC"], tmp_path / "evil2.zip", marker, in_weights=True)
    rc, _, err = run_cli(["export", "--policy", str(evil2), "--out", str(tmp_path / "evil2.onnx")], capsys)
    assert rc == 2 and str(evil2) in err and len(err.strip().splitlines()) == 1
    assert not marker.exists() and not (tmp_path / "evil2.onnx").exists()
    # the control: SB3's own loader, which --trust-code selects, does run the file's code
    with pytest.raises(Exception):
        sb3.SAC.load(evil, device="cpu")
    assert marker.read_text() == "code ran"


def test_zip_without_sidecar_infers_the_algorithm_and_records_it(models, tmp_path):
    for algo in ("PPO", "SAC", "TD3"):
        info = loading.describe_policy(str(models[algo]), trust_code=True)
        assert info["algorithm"] == algo and "from the zip's metadata" in info["assumed"]["algorithm"]
    pol, info = loading.load_policy(str(models["TD3"]), trust_code=True)
    res = bm.run_suite(pol, small_suite(1, 50), progress=False, policy_info=info)
    assert res["policy"]["assumed"]["sidecar"].startswith("none")


# ---------------------------------------------------------------- bad files

def _onnx_with_sidecar(models, tmp_path, **side):
    EX.export_sb3(models["PPO"], tmp_path / "p.onnx")
    meta = json.loads((tmp_path / "p.onnx.json").read_text())
    meta["training_budget"] = _budget()
    meta.update(side)
    (tmp_path / "p.onnx.json").write_text(json.dumps(meta))
    return tmp_path / "p.onnx"


def test_corrupt_or_foreign_files_give_one_line_naming_the_file(models, tmp_path, capsys):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"\x08\x07garbage" * 10)
    (tmp_path / "bad.onnx.json").write_text(json.dumps({"format": "uwarm-onnx-policy/1", "observation_normalization": None,
                                                        "action_repeat": 1, "training_budget": _budget()}))
    for f in (bad, tmp_path / "empty.onnx"):
        if f.name == "empty.onnx":
            f.write_bytes(b"")
            (tmp_path / "empty.onnx.json").write_text((tmp_path / "bad.onnx.json").read_text())
        rc, _, err = run_cli(["evaluate", "--policy", str(f), "--quiet", "--out", str(tmp_path / "r")], capsys)
        assert rc == 2 and str(f) in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    zbad = tmp_path / "bad.zip"
    zbad.write_bytes(b"not a zip at all")
    rc, _, err = run_cli(["export", "--policy", str(zbad), "--out", str(tmp_path / "x.onnx")], capsys)
    assert rc == 2 and str(zbad) in err and "corrupt" in err and len(err.strip().splitlines()) == 1
    # an ONNX policy without its sidecar: refused, saying what to write
    p = _onnx_with_sidecar(models, tmp_path)
    (tmp_path / "p.onnx.json").unlink()
    rc, _, err = run_cli(["evaluate", "--policy", str(p), "--quiet"], capsys)
    assert rc == 2 and "no sidecar" in err and str(tmp_path / "p.onnx.json") in err and '"action_repeat": 1' in err


@pytest.mark.parametrize("side, message", [
    ({"action_repeat": 0}, "field 'action_repeat'"),
    ({"action_repeat": 2.5}, "field 'action_repeat'"),
    ({"training_budget": None}, "field 'training_budget'"),
    ({"observation_normalization": {"mean": [0.0] * 3, "var": [1.0] * 3, "clip": 10.0, "epsilon": 1e-8}},
     "expected 42 numbers"),
    ({"observation_normalization": {"mean": [0.0] * 42, "var": [-1.0] * 42, "clip": 10.0, "epsilon": 1e-8}},
     "field 'observation_normalization/var/0'"),
    ({"observation_normalization": {"mean": [0.0] * 42, "var": [-2.0] * 42, "clip": 10.0, "epsilon": 1e-8}},
     "field 'observation_normalization'"),
    ({"residual": {"base": "my_controller.py", "bound": 0.1}}, "field 'residual'"),
    ({"residual": {"base": "pid", "bound": 0.1}, "kind": "rl"}, "field 'kind'"),
    ({"onnx": {"sha256": "0" * 64}}, "field 'onnx/sha256'"),
    ({"exec": "import os"}, "Additional properties"),
])
def test_bad_sidecars_are_refused_naming_the_field(models, tmp_path, side, message):
    p = _onnx_with_sidecar(models, tmp_path, **side)
    with pytest.raises(loading.PolicySpecError, match=message.replace("(", r"\(")):
        loading.load_policy(str(p))


def test_non_finite_sidecar_numbers_are_refused(models, tmp_path):
    p = _onnx_with_sidecar(models, tmp_path)
    text = (tmp_path / "p.onnx.json").read_text().replace('"wall_time_s": 1.0', '"wall_time_s": Infinity')
    (tmp_path / "p.onnx.json").write_text(text)
    with pytest.raises(loading.PolicySpecError, match="non-finite number Infinity"):
        loading.load_policy(str(p))


def test_graphs_with_custom_operators_or_wrong_shapes_are_refused(tmp_path):
    import onnx
    from onnx import TensorProto, helper

    def save(nodes, name, in_dim=42, out_dim=6, domain=None):
        g = helper.make_graph(nodes, "g", [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["N", in_dim])],
                              [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["N", out_dim])])
        opsets = [helper.make_opsetid("", 17)] + ([helper.make_opsetid(domain, 1)] if domain else [])
        m = helper.make_model(g, opset_imports=opsets)
        onnx.save(m, tmp_path / name)
        return tmp_path / name

    custom = save([helper.make_node("RunPython", ["obs"], ["action"], domain="evil.ops")], "c.onnx", domain="evil.ops")
    with pytest.raises(loading.PolicySpecError, match="not standard ONNX"):
        OP.check_graph(custom)
    body = helper.make_graph([helper.make_node("Identity", ["c"], ["c_out"])], "body",
                             [helper.make_tensor_value_info("i", TensorProto.INT64, []),
                              helper.make_tensor_value_info("c", TensorProto.BOOL, [])],
                             [helper.make_tensor_value_info("c_out", TensorProto.BOOL, [])])
    trip = helper.make_node("Constant", [], ["n"], value=helper.make_tensor("n", TensorProto.INT64, [], [2 ** 62]))
    cond = helper.make_node("Constant", [], ["t"], value=helper.make_tensor("t", TensorProto.BOOL, [], [True]))
    loop = save([trip, cond, helper.make_node("Loop", ["n", "t"], [], body=body),
                 helper.make_node("Identity", ["obs"], ["o6"]),
                 helper.make_node("Slice", ["o6", "s0", "s6", "ax"], ["action"])], "loop.onnx")
    with pytest.raises(loading.PolicySpecError, match="control-flow operator"):
        OP.check_graph(loop)       # a 2⁶² trip count would hang the scorer
    wrong = save([helper.make_node("Identity", ["obs"], ["action"])], "w.onnx", in_dim=10, out_dim=10)
    with pytest.raises(loading.PolicySpecError, match=r"shape \(N, 42\)"):
        OP.check_graph(wrong)


# ---------------------------------------------------------------- residual and action repeat

def test_residual_onnx_policy_adds_its_correction_to_the_built_in_base(models, tmp_path, monkeypatch):
    from underwater_arm.benchmark.residual import ResidualPolicy, combine

    p = _onnx_with_sidecar(models, tmp_path, kind="residual-rl", residual={"base": "pid", "bound": 0.1})
    pol, info = loading.load_policy(str(p))
    assert isinstance(pol, ResidualPolicy) and info["kind"] == "residual-rl" and pol.bound == 0.1
    assert type(pol.base).__name__ == "PID"       # the project's own controller, built from its name
    obs = _obs_batch(5)
    base = loading.load_builtin_policy("pid")
    want = combine(base.predict(obs, episode_start=np.ones(5, bool))[0], OP.OnnxPolicy(p).predict(obs)[0], 0.1)
    np.testing.assert_array_equal(pol.predict(obs, episode_start=np.ones(5, bool))[0], want)


class LinearFeedback:
    """A deterministic stateless test policy a = clip(K·e + D·ė, −1, 1) on the observed tracking
    error e and its rate ė (docs/envs.md, observation layout)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        o = np.asarray(obs, dtype=float)
        e, de = o[..., 12:18], o[..., 18:24]
        return np.clip(20.0 * e + 1.0 * de, -1, 1), state


@pytest.mark.parametrize("k", [1, 7])
def test_action_repeat_equals_a_hand_written_held_action_loop_bit_for_bit(k):
    import underwater_arm  # noqa: F401

    suite = small_suite(2, 200)
    res = bm.run_suite(HeldActionPolicy(LinearFeedback(), k), suite, progress=False, batched=False)
    res_b = bm.run_suite(HeldActionPolicy(LinearFeedback(), k), suite, progress=False, batched=True)
    assert bm.comparable(res)["episodes"] == bm.comparable(res_b)["episodes"]      # batched = single
    for ep, rec in zip(suite.episodes, res["episodes"]):
        env = gym.make(suite.env_id, **bm.env_kwargs(ep))
        obs, _ = env.reset(seed=ep.seed)
        errs, taus, terminated, truncated = [], [], False, False
        for t in range(ep.steps):
            if t % k == 0:
                a = LinearFeedback().predict(obs)[0]
            obs, _, terminated, truncated, info = env.step(a)
            errs.append(info["tracking_error"])
            taus.append(info["tau"])
            if terminated or truncated:
                break
        want = bm.episode_metrics(np.array(errs), np.array(taus), ep.make_model().torque_limits,
                                  terminated=bool(terminated), truncated=bool(truncated))
        for key, v in want.items():
            assert rec[key] == v, key
    if k > 1:       # and holding really changes the closed loop
        plain = bm.run_suite(LinearFeedback(), suite, progress=False, batched=False)
        assert plain["episodes"][0]["rms_error"] != res["episodes"][0]["rms_error"]


def test_action_repeat_from_the_sidecar_is_applied_and_reported(models, tmp_path):
    p = _onnx_with_sidecar(models, tmp_path, action_repeat=10)
    pol, info = loading.load_policy(str(p))
    assert isinstance(pol, HeldActionPolicy) and pol.k == 10
    assert info["action_repeat"] == 10 and info["control_rate_hz"] == 100.0


def test_training_wrapper_shows_the_agent_the_observations_the_harness_does():
    from underwater_arm.benchmark.action_repeat import ActionRepeatWrapper

    k, suite = 9, small_suite(1, 200)
    ep = suite.episodes[0]

    class Recorder(LinearFeedback):
        seen: list = []

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            self.seen.append(np.array(obs, copy=True))
            return super().predict(obs)

    rec = Recorder()
    bm.run_suite(HeldActionPolicy(rec, k), suite, progress=False, batched=False)
    env = ActionRepeatWrapper(gym.make(suite.env_id, **bm.env_kwargs(ep)), k)
    obs, _ = env.reset(seed=ep.seed)
    seen, steps = [obs], 0
    while steps < ep.steps:
        obs, _, term, trunc, info = env.step(LinearFeedback().predict(obs)[0])
        steps += info["action_repeat_steps"]
        if term or trunc or steps >= ep.steps:
            break
        seen.append(obs)
    assert len(seen) == len(rec.seen) == -(-ep.steps // k)
    np.testing.assert_array_equal(np.array(seen), np.array(rec.seen))
