"""The single Gymnasium environment ``UnderwaterArm-v0`` (and its variants)."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from .. import errors
from .._core import _Env
from ._util import capture_state, core_kwargs, reset_trajectory, resolve_model, restore_state
from .video import frame_stride


class UnderwaterArmEnv(gym.Env, EzPickle):
    r"""
    ## Description
    Torque control of the 6-DOF underwater manipulator of Fu et al., "Adaptive sliding mode
    control of underwater manipulator based on nonlinear dynamics model compensation", as
    specified in the project's docs/model.md: Newton–Euler rigid-body dynamics with rotor inertia,
    Morison drag and (implicit) added mass, buoyancy, temperature-dependent joint friction
    (eqs. (14)–(17)) and a Gaussian torque disturbance, integrated at 1 kHz by a Rust
    simulator. The agent must make the joints track a reference trajectory: by default the
    paper's tracking trajectory (Table 2 × 2.5 around q_c, eq. (29)) for 10 s, while the joint
    temperature rises from 15 to 35 °C (unobserved) and the disturbance σ = [5, 20, 15, 10, 8,
    5] N·m acts on every step.

    ## Action Space
    ``Box(-1, 1, (dof,), float32)``: normalised joint torques a. The applied command is
    τ = a ⊙ τ_max, τ_max = [300, 500, 300, 150, 100, 60] N·m for the paper arm, then clipped to
    ±τ_max. Actions are used at the precision given (float64 actions are not rounded to
    float32), so a classical controller's torque τ_c enters exactly as
    ``a = clip(τ_c / τ_max, -1, 1)``.

    ## Observation Space
    ``Box(-high, high, (7·dof + preview·dof,), float64)``, in blocks of dof entries (n = dof),
    with generous finite bounds ``high`` per block (4π rad, 100 rad/s, 8π rad, 200 rad/s, 4π
    rad, 100 rad/s, 1000 rad/s²; preview 4π rad), far outside any state reached before the
    divergence check (3 rad/s); the observation is clamped to them:

    | slice          | content                                     | unit   |
    |----------------|---------------------------------------------|--------|
    | [0, n)         | q, joint positions                          | rad    |
    | [n, 2n)        | q̇, joint velocities                        | rad/s  |
    | [2n, 3n)       | e = q_d − q, tracking error                 | rad    |
    | [3n, 4n)       | ė = q̇_d − q̇, error rate                   | rad/s  |
    | [4n, 5n)       | q_d, reference position now                 | rad    |
    | [5n, 6n)       | q̇_d, reference velocity now                | rad/s  |
    | [6n, 7n)       | q̈_d, reference acceleration now            | rad/s² |
    | [7n + kn, …)   | q_d(t + (k+1)·preview_interval), k < preview | rad    |

    The temperature, the disturbance and the true parameters are not observed. With
    ``observation_noise`` the observation carries additive Gaussian noise (the reward does not).

    ## Rewards
    r = 1 / (1 + p) ∈ (0, 1] with the penalty p = Σ_i w_i e_i² + c Σ_i clip(a_i, −1, 1)² (e after
    the step, w_i = ``tracking_weight``, default 10 rad⁻²; c = ``effort_weight``, default 10⁻³);
    a terminating step pays r = 0 and ends the episode. Every step of tracking, however bad,
    pays more than 0, so crashing early never beats tracking badly (for any discount).
    ``info`` keeps the penalty terms: reward_tracking = −Σ_i w_i e_i², reward_effort =
    −c Σ_i clip(a_i, −1, 1)², so r = 1 / (1 − reward_tracking − reward_effort) (0 on termination).

    ## Starting State
    On the reference trajectory: q(0) = q_d(0), q̇(0) = q̇_d(0) (so e = ė = 0), t = 0,
    temperature at the schedule's start. The physics RNG stream (disturbance) is seeded with
    the reset seed, the scenario stream (random trajectory, domain randomisation, observation
    noise) with seed ^ 0x9E3779B97F4A7C15. A reset without a seed continues a seeded chain.

    ## Episode End
    - Termination: the simulation diverged (NaN/inf, or a joint faster than its divergence
      speed, 3 rad/s for the paper arm) or a joint left its position limits (±170°).
    - Truncation: after ``episode_duration`` (10 s = 10 000 steps at the default 1 ms control
      period, ``episode_duration / (control_period · frame_skip)`` steps in general); the env
      truncates by itself, the registration adds no TimeLimit.

    ``info`` of every step: "tracking_error" (e, rad), "tau" (applied torque after clipping,
    N·m), "disturbance_torque", "friction_torque", "reward_tracking", "reward_effort", and with
    ``hydrodynamic_info=True`` "hydrodynamic_torque" (drag + added mass + buoyancy, N·m). With frame_skip > 1 the torques are
    means over the control period.

    ## Arguments
    ```python
    import gymnasium as gym
    env = gym.make("UnderwaterArm-v0", frame_skip=10, observation_noise=1e-4)
    ```
    All keyword-only; ``None`` means the scenario default given here; an unknown keyword
    raises ``TypeError``, a bad value ``underwater_arm.errors.InvalidParameterError`` (a
    ``ValueError``).

    | argument | default | meaning |
    |---|---|---|
    | render_mode | None | "rgb_array" (arm and reference pose, headless) or "human" (a window, one frame per 1/25 s of simulated time, real time); record real-time videos with ``underwater_arm.envs.RecordVideo`` |
    | model | paper arm | an ``ArmModel`` or a path to an arm file (TOML; ``.urdf`` via ``ArmModel.from_urdf``) |
    | frame_skip | 1 | simulator steps (dt = 1 ms) per env step |
    | control_period | dt | alternative to frame_skip, in s (a multiple of dt) |
    | episode_duration | 10.0 | episode length, s |
    | trajectory | "paper_tracking" | a ``FourierTrajectory``, a ``RandomFourierTrajectories`` (a fresh draw per reset), "paper_tracking", "paper_excitation" or "random" |
    | disturbance | "gaussian" | kind name ("gaussian", "held", "ou", "impulse", "step", "periodic", "none"), a ``Disturbance``, or None (none) |
    | disturbance_scale | 1.0 | factor on the kind's base scale (the paper's σ for 6 joints, 4 % of τ_max otherwise), or per-joint values in N·m |
    | disturbance_params | per kind | the kind's parameters: held (0.1 s), ou (0.1 s), impulse (5 s, 0.1 s), step (5 s), periodic (0.5 Hz, 0 rad) |
    | temperature | 15 → 35 °C over the episode | a ``TemperatureSchedule`` or a constant in °C |
    | hydrodynamics, buoyancy, friction | the model's (all on) | switch drag + added mass, buoyancy, joint friction |
    | current | the model's (0) | uniform water current (3,), m/s, base frame |
    | observation_noise | 0 | Gaussian σ, one value or one per observation entry |
    | domain_randomization | None | dict of ranges drawn per reset: "mass", "friction", "drag", "added_mass" (factor (low, high)), "current" (half-width, m/s, one or three values) |
    | preview | 0 | number of future reference positions in the observation |
    | preview_interval | 0.01 | s between them |
    | tracking_weight | 10 | w_i, rad⁻² (one value or per joint) |
    | effort_weight | 1e-3 | c |
    | terminate_on_joint_limit | True | terminate when a joint leaves its limits |
    | max_episode_steps | None | extra cap on the episode's steps |
    | hydrodynamic_info | False | also report info["hydrodynamic_torque"] (opt-in: one more inverse-dynamics pass per simulator step, about a third of the physics step's cost) |
    | width, height | 480, 480 | frame size of rgb_array rendering, pixels |

    ``reset(options={"trajectory": FourierTrajectory})`` replaces the reference for that episode.

    ## Version History
    - v0: initial version (paper scenario; random-trajectory variant UnderwaterArmRandom-v0).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 1000}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        model: Any = None,
        frame_skip: int | None = None,
        control_period: float | None = None,
        episode_duration: float | None = None,
        trajectory: Any = None,
        disturbance: Any = "gaussian",
        disturbance_scale: Any = None,
        disturbance_params: Any = None,
        temperature: Any = None,
        hydrodynamics: bool | None = None,
        buoyancy: bool | None = None,
        friction: bool | None = None,
        current: Any = None,
        observation_noise: Any = None,
        domain_randomization: dict[str, Any] | None = None,
        preview: int | None = None,
        preview_interval: float | None = None,
        tracking_weight: Any = None,
        effort_weight: float | None = None,
        terminate_on_joint_limit: bool | None = None,
        max_episode_steps: int | None = None,
        hydrodynamic_info: bool = False,
        width: int = 480,
        height: int = 480,
    ) -> None:
        kwargs = dict(
            model=model, frame_skip=frame_skip, control_period=control_period,
            episode_duration=episode_duration, trajectory=trajectory, disturbance=disturbance,
            disturbance_scale=disturbance_scale, disturbance_params=disturbance_params,
            temperature=temperature, hydrodynamics=hydrodynamics, buoyancy=buoyancy,
            friction=friction, current=current, observation_noise=observation_noise,
            domain_randomization=domain_randomization, preview=preview,
            preview_interval=preview_interval, tracking_weight=tracking_weight,
            effort_weight=effort_weight,
            terminate_on_joint_limit=terminate_on_joint_limit, max_episode_steps=max_episode_steps,
            hydrodynamic_info=hydrodynamic_info,
        )
        EzPickle.__init__(self, render_mode, width=width, height=height, **kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise errors.InvalidParameterError(
                f"render_mode = {render_mode!r}: expected None, 'human' or 'rgb_array'"
            )
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 4096:
                raise errors.InvalidParameterError(f"{name} = {v!r}: expected an integer from 16 to 4096 pixels")
        self.arm_model = resolve_model(kwargs.pop("model"))
        self._core = _Env(self.arm_model, **core_kwargs(self.arm_model, **kwargs))
        n, d = self._core.dof, self._core.obs_dim
        high = self._core.observation_high
        self.dof = n
        self.action_space = spaces.Box(-1.0, 1.0, (n,), np.float32)
        self.observation_space = spaces.Box(-high, high, (d,), np.float64)
        self.torque_limits = self._core.torque_limits
        self.control_period = self._core.control_period
        self.episode_steps = self._core.episode_steps
        self.metadata = dict(self.metadata, render_fps=max(1, int(round(1.0 / self.control_period))))
        self.render_mode = render_mode
        self._size = (width, height)
        self._renderer: Any = None
        # "human" mode draws one frame per 1/VIDEO_FPS s of simulated time, paced to real time.
        self._frame_stride = frame_stride(self.control_period)
        self._steps_since_reset = 0
        self._seeded = False
        self._last_obs: np.ndarray | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, np.integer):
            seed = int(seed)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64):
            raise errors.InvalidParameterError(f"seed = {seed!r}: expected an integer from 0 to 2**64 - 1, or None")
        super().reset(seed=seed)
        trajectory = reset_trajectory(options)
        if seed is None and not self._seeded:
            # Gymnasium semantics: an env never seeded starts from OS entropy (np_random).
            seed = int(self.np_random.integers(0, 2**63))
        if seed is not None:
            self._seeded = True
        obs = self._core.reset(seed, trajectory)
        self._last_obs = obs
        self._steps_since_reset = 0
        if self.render_mode == "human":
            self.render()
        return obs, {}

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        # The core refuses an action that is not a float or integer array of dof values
        # (InvalidParameterError naming its dtype, InputTypeError, SizeMismatchError).
        out = self._core.step(action)
        self._last_obs = out[0]
        self._steps_since_reset += 1
        if self.render_mode == "human" and (self._steps_since_reset % self._frame_stride == 0 or out[2] or out[3]):
            self.render()
        return out

    # -- state capture ----------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """The running state (simulator state, RNG streams, time, temperature, trajectory,
        episode counters; picklable): :meth:`set_state` on an env made with the same arguments
        continues bit-identically. ``copy.deepcopy`` and ``pickle`` of a running env use it."""
        return capture_state(self, "_last_obs")

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_state` of an env made with the same arguments."""
        restore_state(self, state, "_last_obs")

    def __getstate__(self) -> dict[str, Any]:
        d = EzPickle.__getstate__(self)
        d["_uwarm_state"] = self.get_state()
        return d

    def __setstate__(self, d: dict[str, Any]) -> None:
        d = dict(d)
        st = d.pop("_uwarm_state", None)
        EzPickle.__setstate__(self, d)
        if st is not None:
            self.set_state(st)

    @property
    def time(self) -> float:
        """Simulation time since reset (s)."""
        return self._core.time

    @property
    def temperature(self) -> float:
        """Joint temperature now (°C); not part of the observation."""
        return self._core.temperature

    @property
    def trajectory(self) -> Any:
        """The current episode's reference trajectory (a ``FourierTrajectory``)."""
        return self._core.trajectory

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Create the env with render_mode="rgb_array" or "human".'
            )
            return None
        if self._renderer is None:
            from .rendering import ArmRenderer

            fps = 1.0 / (self._frame_stride * self.control_period)
            self._renderer = ArmRenderer(self.arm_model, self.render_mode, *self._size, fps=fps)
        obs = self._last_obs
        n = self.dof
        q = obs[:n] if obs is not None else np.zeros(n)
        q_ref = obs[4 * n:5 * n] if obs is not None else q
        return self._renderer.draw(q, q_ref, self._core.time)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
