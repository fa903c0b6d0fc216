"""The single Gymnasium environment: registration, conformance, the paper
scenario, arguments, bad input (§7), rendering."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm import errors
from underwater_arm.envs import ENV_IDS, RandomFourierTrajectories, UnderwaterArmEnv

INFO_KEYS = {
    "tracking_error",
    "tau",
    "disturbance_torque",
    "friction_torque",
    "reward_tracking",
    "reward_effort",
}
TAU_MAX = np.array([300.0, 500.0, 300.0, 150.0, 100.0, 60.0])
SIGMA = np.array([5.0, 20.0, 15.0, 10.0, 8.0, 5.0])


def pd_action(obs: np.ndarray, kp=(3000, 6000, 3000, 1500, 800, 400), kd=(300, 600, 300, 150, 80, 40)) -> np.ndarray:
    """A PD tracker on the observation (classical policy: a = clip(τ_c/τ_max, −1, 1))."""
    n = 6
    tau = np.asarray(kp) * obs[2 * n:3 * n] + np.asarray(kd) * obs[3 * n:4 * n]
    return np.clip(tau / TAU_MAX, -1.0, 1.0)


# --- registration -------------------------------------------------------------------------


def test_ids_are_registered_with_entry_points():
    for env_id in ENV_IDS:
        spec = gym.spec(env_id)
        # no TimeLimit: the env truncates by itself (test_episode_length_follows_episode_duration)
        assert spec.max_episode_steps is None
        assert isinstance(spec.entry_point, str) and isinstance(spec.vector_entry_point, str)
    assert gym.spec("UnderwaterArmRandom-v0").kwargs == {"trajectory": "random"}


@pytest.mark.parametrize("kw, steps", [({}, 10_000), ({"episode_duration": 20.0}, 20_000),
                                       ({"episode_duration": 20.0, "frame_skip": 5}, 4_000),
                                       ({"episode_duration": 3.0, "frame_skip": 4}, 750)])
def test_episode_length_follows_episode_duration(kw, steps):
    """gym.make and make_vec truncate exactly at episode_duration / (1 ms · frame_skip) steps,
    never earlier (no registration TimeLimit)."""
    env = gym.make("UnderwaterArm-v0", **kw)
    env.reset(seed=0)
    zero = np.zeros(6, np.float32)
    for n in range(1, steps + 1):
        _, _, term, trunc, _ = env.step(zero)
        assert not term
        if trunc:
            break
    assert (n, trunc) == (steps, True)
    venv = gym.make_vec("UnderwaterArm-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=0)
    for n in range(1, steps + 1):
        _, _, term, trunc, _ = venv.step(np.zeros((2, 6), np.float32))
        if trunc.any():
            break
    assert (n, bool(trunc.all())) == (steps, True)


def test_make_with_module_prefix_works_without_prior_import():
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('underwater_arm:UnderwaterArm-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs.shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(42,)"


# --- conformance --------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_gymnasium_and_sb3_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        check_env(env.unwrapped)
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped, skip_render_check=False)
        check_env(gym.make(env_id, preview=3, observation_noise=1e-3, frame_skip=4).unwrapped)


def _rollout(env: gym.Env, seed: int, steps: int, policy_seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(policy_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, r, te, tr, info = env.step(rng.uniform(-1, 1, 6))
        out += [obs, np.array([r]), info["disturbance_torque"]]
        if te or tr:
            obs, _ = env.reset()
            out.append(obs)
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_rollout_different_seed_different(env_id):
    a = _rollout(gym.make(env_id), 3, 300)
    b = _rollout(gym.make(env_id), 3, 300)
    c = _rollout(gym.make(env_id), 4, 300)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_unseeded_envs_differ():
    a = gym.make("UnderwaterArm-v0")
    b = gym.make("UnderwaterArm-v0")
    a.reset()
    b.reset()
    z = np.zeros(6)
    assert not np.array_equal(a.step(z)[4]["disturbance_torque"], b.step(z)[4]["disturbance_torque"])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observations_stay_in_the_space_over_long_random_rollouts(env_id):
    env = gym.make(env_id, domain_randomization={"mass": (0.8, 1.2), "current": 0.3})
    space = env.observation_space
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=1)
    ends = 0
    for k in range(8000):
        # Alternate held full-torque bursts (which end episodes), random actions and PD tracking.
        if k % 2000 == 0:
            burst = np.sign(rng.uniform(-1, 1, 6))
        phase = (k // 2000) % 3
        a = burst if phase == 1 else rng.uniform(-1, 1, 6) if phase == 2 else pd_action(obs)
        obs, r, te, tr, info = env.step(a)
        assert space.contains(obs) and np.all(np.isfinite(obs))
        assert np.isfinite(r)
        if te or tr:
            ends += 1
            obs, _ = env.reset()
            assert space.contains(obs)
    assert ends >= 1


def test_pickle_round_trip():
    env = gym.make("UnderwaterArm-v0", frame_skip=2, observation_noise=1e-3,
                   trajectory=RandomFourierTrajectories(max_velocity=1.0))
    clone = pickle.loads(pickle.dumps(env))
    a = _rollout(env, 5, 50)
    b = _rollout(clone, 5, 50)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    d = RandomFourierTrajectories(harmonics=3, coefficient_bound=0.2)
    d2 = pickle.loads(pickle.dumps(d))
    assert np.array_equal(d.sample(7).a, d2.sample(7).a) and d2.harmonics == 3


def test_docstring_follows_the_gymnasium_template():
    doc = UnderwaterArmEnv.__doc__
    sections = ["Description", "Action Space", "Observation Space", "Rewards", "Starting State",
                "Episode End", "Arguments", "Version History"]
    positions = [doc.index(f"## {s}") for s in sections]
    assert positions == sorted(positions)


# --- the paper scenario, reward and info ----------------------------------------------------


def test_paper_scenario_starts_on_the_trajectory_and_tracks_to_truncation():
    env = gym.make("UnderwaterArm-v0")
    obs, info = env.reset(seed=0)
    assert info == {}
    ref = ua.FourierTrajectory.paper_tracking()
    q0, qd0, _ = ref(0.0)
    np.testing.assert_array_equal(obs[:6], q0)
    np.testing.assert_array_equal(obs[6:12], qd0)
    np.testing.assert_array_equal(obs[12:24], 0.0)
    assert env.unwrapped.temperature == 15.0
    dist = []
    for k in range(10_000):
        obs, r, te, tr, info = env.step(pd_action(obs))
        dist.append(info["disturbance_torque"])
        assert not te, f"terminated at step {k}"
        if tr:
            break
    assert k == 9_999 and tr, "truncated after 10 s = 10 000 steps"
    assert env.unwrapped.time == pytest.approx(10.0, abs=1e-9)
    assert env.unwrapped.temperature == pytest.approx(35.0)
    # The paper's white Gaussian disturbance: sample σ within 3 % of [5, 20, 15, 10, 8, 5] N·m.
    np.testing.assert_allclose(np.std(dist, axis=0), SIGMA, rtol=0.03)
    # The reference at the end is q_d(10 s) of eq. (29).
    np.testing.assert_allclose(obs[24:30], ref(env.unwrapped.time)[0], atol=0, rtol=0)


def test_reward_is_one_over_one_plus_the_penalty_and_info_is_consistent():
    env = gym.make("UnderwaterArm-v0")
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(2)
    for _ in range(500):
        a = rng.uniform(-1.3, 1.3, 6)
        obs, r, te, tr, info = env.step(a)
        assert set(info) == INFO_KEYS
        assert r == 1.0 / (1.0 - info["reward_tracking"] - info["reward_effort"])
        assert 0.0 < r <= 1.0
        e = obs[12:18]
        np.testing.assert_array_equal(info["tracking_error"], e)
        assert info["reward_tracking"] == pytest.approx(-10.0 * np.sum(e**2), rel=1e-12)
        assert info["reward_effort"] == pytest.approx(-1e-3 * np.sum(np.clip(a, -1, 1) ** 2), rel=1e-12)
        p = 10.0 * np.sum(e**2) + 1e-3 * np.sum(np.clip(a, -1, 1) ** 2)
        assert r == pytest.approx(1.0 / (1.0 + p), rel=1e-14)
        np.testing.assert_allclose(info["tau"], np.clip(a * TAU_MAX, -TAU_MAX, TAU_MAX), rtol=1e-15)


def test_termination_on_joint_limits_pays_zero_and_ends_the_episode():
    model = ua.ArmModel.paper()
    env = gym.make("UnderwaterArm-v0", trajectory=ua.FourierTrajectory(np.zeros((1, 6)), np.zeros((1, 6)), np.zeros(6), 1.0))
    env.reset(seed=0)
    for k in range(1, 3000):
        obs, r, te, tr, info = env.step(np.ones(6))
        if te:
            break
    assert te and not tr and env.unwrapped._core.joint_limit_violated
    lim = model.position_limits
    assert np.any((obs[:6] < lim[:, 0]) | (obs[:6] > lim[:, 1]))
    assert r == 0.0
    assert info["reward_tracking"] == pytest.approx(-10.0 * np.sum(obs[12:18] ** 2), rel=1e-12)
    with pytest.raises(errors.StateError):
        env.unwrapped.step(np.zeros(6))


# --- arguments ------------------------------------------------------------------------------


def test_frame_skip_and_control_period():
    env = gym.make("UnderwaterArm-v0", control_period=0.01)
    assert env.unwrapped.episode_steps == 1000 and env.unwrapped.metadata["render_fps"] == 100
    env.reset(seed=0)
    env.step(np.zeros(6))
    assert env.unwrapped.time == pytest.approx(0.01, abs=1e-12)
    assert gym.make("UnderwaterArm-v0", frame_skip=5, episode_duration=2.0).unwrapped.episode_steps == 400


def test_effect_toggles_reach_the_physics():
    z = np.zeros(6)
    env = gym.make("UnderwaterArm-v0", hydrodynamics=False, buoyancy=False, friction=False, disturbance=None,
                   hydrodynamic_info=True)
    env.reset(seed=0)
    info = env.step(z)[4]
    np.testing.assert_array_equal(info["hydrodynamic_torque"], 0.0)
    np.testing.assert_array_equal(info["friction_torque"], 0.0)
    np.testing.assert_array_equal(info["disturbance_torque"], 0.0)
    wet = gym.make("UnderwaterArm-v0", hydrodynamic_info=True)
    wet.reset(seed=0)
    info = wet.step(z)[4]
    assert np.all(np.abs(info["hydrodynamic_torque"][:3]) > 0.1)
    assert np.all(np.abs(info["friction_torque"]) > 0.1)
    cur = gym.make("UnderwaterArm-v0", current=(0.5, 0.0, 0.0), disturbance=None, hydrodynamic_info=True)
    still = gym.make("UnderwaterArm-v0", disturbance=None, hydrodynamic_info=True)
    cur.reset(seed=0)
    still.reset(seed=0)
    assert not np.array_equal(cur.step(z)[4]["hydrodynamic_torque"], still.step(z)[4]["hydrodynamic_torque"])


def test_disturbance_kind_and_scale():
    def sample_std(**kw):
        env = gym.make("UnderwaterArm-v0", **kw)
        obs, _ = env.reset(seed=0)
        d = [env.step(pd_action(obs))[4]["disturbance_torque"] for _ in range(3000)]
        return np.std(d, axis=0)

    np.testing.assert_allclose(sample_std(disturbance_scale=2.0), 2 * SIGMA, rtol=0.05)
    np.testing.assert_allclose(sample_std(disturbance_scale=[1, 1, 1, 1, 1, 1]), np.ones(6), rtol=0.05)
    env = gym.make("UnderwaterArm-v0", disturbance="step", disturbance_scale=[1, 2, 3, 4, 5, 6], disturbance_params=[0.002])
    env.reset(seed=0)
    d = [env.step(np.zeros(6))[4]["disturbance_torque"] for _ in range(4)]
    np.testing.assert_array_equal(d[0], 0.0)
    np.testing.assert_array_equal(d[3], [1, 2, 3, 4, 5, 6])
    env = gym.make("UnderwaterArm-v0", disturbance=ua.Disturbance.gaussian(np.ones(6)), temperature=ua.TemperatureSchedule.constant(20.0))
    env.reset(seed=0)
    env.step(np.zeros(6))
    assert env.unwrapped.temperature == 20.0


def test_reset_options_trajectory_and_random_distribution():
    env = gym.make("UnderwaterArm-v0")
    ex = ua.FourierTrajectory.paper_excitation()
    obs, _ = env.reset(seed=0, options={"trajectory": ex})
    np.testing.assert_array_equal(obs[:6], ex(0.0)[0])
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[:6], ua.FourierTrajectory.paper_tracking()(0.0)[0])
    rnd = gym.make("UnderwaterArmRandom-v0")
    starts = {tuple(rnd.reset(seed=s)[0][:6]) for s in range(5)}
    assert len(starts) == 5
    dist = RandomFourierTrajectories(max_velocity=0.5)
    for s in range(5):
        t = dist.sample(s)
        qd = np.array([t(k * 0.01)[1] for k in range(1000)])
        assert np.max(np.abs(qd)) <= 0.5 + 1e-12
        np.testing.assert_array_equal(t.a, dist.sample(s).a)


def test_preview_observation():
    env = gym.make("UnderwaterArm-v0", preview=4, preview_interval=0.02)
    assert env.observation_space.shape == (66,)
    env.reset(seed=0)
    obs = env.step(np.zeros(6))[0]
    t = env.unwrapped.time
    ref = ua.FourierTrajectory.paper_tracking()
    for k in range(4):
        np.testing.assert_array_equal(obs[42 + 6 * k:48 + 6 * k], ref(t + (k + 1) * 0.02)[0])


def test_domain_randomization_changes_dynamics_per_seed():
    def first_q(seed):
        env = gym.make("UnderwaterArm-v0", disturbance=None,
                       domain_randomization={"mass": (0.5, 1.5), "friction": (0.5, 1.5), "drag": (0.5, 2), "added_mass": (0.5, 2)})
        env.reset(seed=seed)
        return env.step(np.zeros(6))[0][:6]

    assert np.array_equal(first_q(0), first_q(0))
    assert not np.array_equal(first_q(0), first_q(1))


def test_model_argument_accepts_an_arm_model_and_a_path(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text(ua.ArmModel.paper_toml())
    a = _rollout(gym.make("UnderwaterArm-v0", model=str(path)), 1, 20)
    b = _rollout(gym.make("UnderwaterArm-v0", model=ua.ArmModel.paper()), 1, 20)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


# --- bad input ------------------------------------------------------------------------------


def test_bad_actions_raise_clear_errors():
    env = gym.make("UnderwaterArm-v0")
    env.reset(seed=0)
    raw = env.unwrapped
    with pytest.raises(errors.ShapeError):
        env.step(np.zeros(5))
    with pytest.raises(errors.InputError):
        env.step(np.zeros((1, 6)))
    with pytest.raises(errors.NonFiniteError):
        env.step(np.array([0, 0, np.nan, 0, 0, 0]))
    with pytest.raises(errors.NonFiniteError):
        env.step(np.array([0, 0, 0, np.inf, 0, 0], dtype=np.float32))
    for bad in (np.array(["a"] * 6), np.zeros(6, dtype=complex), np.zeros(6, dtype=bool), np.zeros(6, dtype=object)):
        with pytest.raises(errors.InputError):
            raw.step(bad)
    with pytest.raises(errors.InputError):
        raw.step("left")
    assert raw._core.steps == 0, "rejected actions do not move the env"


def test_step_before_reset_and_after_the_end():
    with pytest.raises(gym.error.ResetNeeded):
        gym.make("UnderwaterArm-v0").step(np.zeros(6))
    raw = UnderwaterArmEnv()
    with pytest.raises(errors.StateError):
        raw.step(np.zeros(6))
    raw = UnderwaterArmEnv(episode_duration=0.002)
    raw.reset(seed=0)
    raw.step(np.zeros(6))
    assert raw.step(np.zeros(6))[3]
    with pytest.raises(errors.StateError):
        raw.step(np.zeros(6))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"frame_skip": 0},
        {"frame_skip": 1.5},
        {"frame_skip": "2"},
        {"frame_skip": 2, "control_period": 0.002},
        {"control_period": 0.0015},
        {"episode_duration": -1.0},
        {"episode_duration": float("nan")},
        {"trajectory": "circle"},
        {"trajectory": 3},
        {"disturbance": "wind"},
        {"disturbance_scale": -1.0},
        {"disturbance_scale": [1, 2]},
        {"temperature": "hot"},
        {"temperature": float("inf")},
        {"hydrodynamics": "yes"},
        {"current": (1.0, 2.0)},
        {"observation_noise": -0.1},
        {"observation_noise": [0.1] * 5},
        {"domain_randomization": {"mass": (1.2, 0.8)}},
        {"domain_randomization": {"colour": (0.5, 1.5)}},
        {"domain_randomization": [0.5, 1.5]},
        {"preview": -1},
        {"preview_interval": 0.0},
        {"tracking_weight": -1.0},
        {"effort_weight": float("nan")},
        {"render_mode": "ascii"},
        {"model": 42},
    ],
)
@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes")
def test_bad_keyword_values_raise_input_errors(kwargs):
    with pytest.raises(errors.InputError):
        gym.make("UnderwaterArm-v0", **kwargs)


def test_unknown_keyword_raises_type_error():
    with pytest.raises(TypeError):
        gym.make("UnderwaterArm-v0", frameskip=2)
    with pytest.raises(TypeError):
        ua._core._Env(ua.ArmModel.paper(), frameskip=2)


def test_bad_model_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[[joint]]\nlink = { mass = -1.0 }\n")
    with pytest.raises(errors.ConfigError):
        gym.make("UnderwaterArm-v0", model=bad)
    garbage = tmp_path / "garbage.toml"
    garbage.write_text("this is = = not toml")
    with pytest.raises(errors.ConfigError):
        gym.make("UnderwaterArm-v0", model=str(garbage))
    with pytest.raises(errors.ArmFileError):
        gym.make("UnderwaterArm-v0", model=tmp_path / "missing.toml")


def test_bad_reset_arguments():
    env = gym.make("UnderwaterArm-v0")
    with pytest.raises(errors.InputError):
        env.reset(seed=0, options={"trajectory": "paper"})
    with pytest.raises(errors.InputError):
        env.reset(seed=0, options={"speed": 2})
    two_joint = ua.FourierTrajectory(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(2), 1.0)
    with pytest.raises(errors.ShapeError):
        env.reset(seed=0, options={"trajectory": two_joint})


# --- rendering ------------------------------------------------------------------------------


def test_rgb_array_draws_arm_and_reference():
    env = gym.make("UnderwaterArm-v0", render_mode="rgb_array", width=240, height=200)
    env.reset(seed=0)
    f0 = env.render()
    assert f0.shape == (200, 240, 3) and f0.dtype == np.uint8
    for _ in range(300):
        env.step(np.full(6, -1.0))
    f1 = env.render()
    assert f1.std() > 5 and not np.array_equal(f0, f1)
    blue = (f1[..., 2] > 150) & (f1[..., 0] < 80)
    orange = (f1[..., 0] > 200) & (f1[..., 1] > 100) & (f1[..., 1] < 170) & (f1[..., 2] < 80)
    assert blue.sum() > 50 and orange.sum() > 50, "both the arm and its reference are drawn"
    env.close()


def test_human_mode_works_headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("UnderwaterArm-v0", render_mode="human", frame_skip=50)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(6))
    assert env.render() is None
    env.close()


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gym.make("UnderwaterArm-v0", render_mode="rgb_array", frame_skip=50, episode_duration=1.0, width=160, height=160)
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(6))
        done = te or tr
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_record_video_plays_in_real_time_at_25_fps(tmp_path):
    # Gymnasium's RecordVideo takes one frame per step at render_fps = the 1 kHz control rate;
    # underwater_arm.envs.RecordVideo keeps one frame per 1/25 s of simulated time.
    pytest.importorskip("moviepy")
    from moviepy import VideoFileClip

    from underwater_arm.envs import RecordVideo

    env = gym.make("UnderwaterArm-v0", render_mode="rgb_array", episode_duration=1.0, width=160, height=160)
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    assert env.frame_stride == 40
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(6))
        steps, done = steps + 1, te or tr
    env.close()
    assert steps == 1000
    (video,) = list((tmp_path / "videos").glob("*.mp4"))
    clip = VideoFileClip(str(video))
    try:
        assert clip.fps == pytest.approx(25.0)
        # 1 + 1000/40 frames at 25 fps: the 1 s episode plays in about 1 s
        assert clip.duration == pytest.approx(26 / 25, abs=0.05)
    finally:
        clip.close()


def test_record_video_rejects_a_bad_frame_rate():
    from underwater_arm.envs import RecordVideo

    env = gym.make("UnderwaterArm-v0", render_mode="rgb_array")
    with pytest.raises(errors.InvalidParameterError, match="fps"):
        RecordVideo(env, "unused", fps=0)
    env.close()


def test_float32_actions_contiguous_or_strided_step_alike_and_info_dicts_are_fresh():
    # A contiguous float32 action is read directly, a strided one by the general path: the same
    # episode, bit for bit. Each step's info is a new dict (the keys come from a template): what a
    # caller adds to one does not reach the next, and the keys keep their documented order.
    a_env, b_env = gym.make("UnderwaterArm-v0"), gym.make("UnderwaterArm-v0")
    a_env.reset(seed=5)
    b_env.reset(seed=5)
    rng = np.random.default_rng(5)
    for _ in range(50):
        act = rng.uniform(-1, 1, 6).astype(np.float32)
        strided = np.repeat(act, 2)[::2]
        assert not strided.flags.c_contiguous
        oa, ra, _, _, ia = a_env.step(act)
        ob, rb, _, _, ib = b_env.step(strided)
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb and list(ia) == list(ib) == ["tracking_error", "tau", "disturbance_torque", "friction_torque", "reward_tracking", "reward_effort"]
        ia["mine"] = 1
        ia["tau"][:] = np.nan
    _, _, _, _, info = a_env.step(np.zeros(6, np.float32))
    assert "mine" not in info and np.all(np.isfinite(info["tau"]))
    with pytest.raises(errors.UnderwaterArmError, match="action"):
        a_env.step(np.zeros(5, np.float32))
    env = gym.make("UnderwaterArm-v0", hydrodynamic_info=True)
    env.reset(seed=5)
    assert "hydrodynamic_torque" in env.step(np.zeros(6, np.float32))[4]
