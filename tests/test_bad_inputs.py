"""The bad-input corpus of the simulation core, the model parsers and the ArmModel /
Simulator / identification bindings: one row per input, with the exception class it must
raise and text its message must contain (the argument, field or value it names).

Every row once crashed, hung, returned NaN/inf, or raised an error that named nothing. The
outcomes allowed for bad input are only the documented ``underwater_arm.errors`` classes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm import errors
from underwater_arm.identification import generate_identification_data, identify

Z = np.zeros(6)
ONE = np.ones(6)
ARM = ua.ArmModel.paper()

# ---------------------------------------------------------------- URDF texts

INERTIAL = '<inertial><mass value="{m}"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'


def link(name: str, m: str = "1", i: str = "0.1") -> str:
    return f'<link name="{name}">{INERTIAL.format(m=m, i=i)}</link>'


def joint(name: str, parent: str, child: str, kind: str = "revolute") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            '<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>')


def robot(*parts: str) -> str:
    return "<robot name='r'>" + "".join(parts) + "</robot>"


URDFS = {
    "cycle": robot(link("base"), link("a"), link("b"), joint("j1", "base", "a"), joint("j2", "a", "b"), joint("j3", "b", "a")),
    "cycle_fixed": robot(link("base"), link("a"), link("b"), joint("j1", "base", "a"), joint("j2", "a", "b", "fixed"), joint("j3", "b", "a", "fixed")),
    "cycle_no_root": robot(link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")),
    "self_parent": robot(link("base"), link("a"), joint("j1", "base", "a"), joint("j2", "a", "a")),
    "nested_50000": "<robot name='r'>" + "<x>" * 50_000 + "</x>" * 50_000 + "</robot>",
    "negative_mass": robot(link("base"), link("a", m="-2"), joint("j", "base", "a")),
    "nan_mass": robot(link("base"), link("a", m="nan"), joint("j", "base", "a")),
    "inf_mass": robot(link("base"), link("a", m="inf"), joint("j", "base", "a")),
    "negative_inertia": robot(link("base"), link("a", i="-0.5"), joint("j", "base", "a")),
    "inf_inertia": robot(link("base"), link("a", i="inf"), joint("j", "base", "a")),
    "unknown_child": robot(link("base"), joint("j", "base", "ghost")),
    "not_xml": "<robot><link name='a'>",
}

# (row id, URDF key, message fragments)
URDF_ROWS = [
    ("urdf_joint_cycle", "cycle", ["link 'a'", "j1", "j3", "tree"]),
    ("urdf_joint_cycle_fixed", "cycle_fixed", ["link 'a'", "tree"]),
    ("urdf_cycle_without_root", "cycle_no_root", ["cycle"]),
    ("urdf_self_parent", "self_parent", ["joint 'j2'", "'a'", "own parent"]),
    ("urdf_50000_nested_elements", "nested_50000", ["nested", "at most 64"]),
    ("urdf_negative_mass", "negative_mass", ["link 'a' inertial mass", "-2", "≥ 0 kg"]),
    ("urdf_nan_mass", "nan_mass", ["link 'a' inertial mass"]),
    ("urdf_inf_mass", "inf_mass", ["link 'a' inertial mass", "inf"]),
    ("urdf_negative_inertia", "negative_inertia", ["link 'a' inertial inertia", "positive semi-definite"]),
    ("urdf_inf_inertia", "inf_inertia", ["link 'a' inertial inertia", "finite"]),
    ("urdf_unknown_child", "unknown_child", ["joint 'j' child", "ghost"]),
    ("urdf_not_xml", "not_xml", ["document"]),
]


@pytest.mark.parametrize("row, key, fragments", URDF_ROWS, ids=[r[0] for r in URDF_ROWS])
def test_bad_urdf(tmp_path: Path, row: str, key: str, fragments: list[str]) -> None:
    p = tmp_path / f"{row}.urdf"
    p.write_text(URDFS[key])
    with pytest.raises(errors.UrdfError) as e:
        ua.ArmModel.from_urdf(p)
    assert e.value.file == str(p)
    for f in fragments:
        assert f in str(e.value), (f, str(e.value))


def test_urdf_with_30000_fixed_joints_loads_and_merges_them(tmp_path: Path) -> None:
    # Was quadratic (12 s); the chain's 30,001 unit masses 0.1 m apart merge into one body
    # whose COM is at the mean position (closed form).
    n = 30_000
    parts = [link("base"), link("a"), joint("j", "base", "a")]
    for k in range(1, n + 1):
        parts += [link(f"f{k}"), joint(f"fj{k}", "a" if k == 1 else f"f{k - 1}", f"f{k}", "fixed")]
    p = tmp_path / "long.urdf"
    p.write_text(robot(*parts))
    arm = ua.ArmModel.from_urdf(p, gravity=(0.0, -9.81, 0.0))
    assert arm.dof == 1
    # Gravity along −y on the merged COM at x = 0.1·n/2 (m): G = ∂V/∂q = m g x (closed form).
    tau = arm.generalized_gravity([0.0])
    np.testing.assert_allclose(tau, [(n + 1) * 9.81 * (0.1 * n / 2)], rtol=1e-9)


# ---------------------------------------------------------------- TOML arm files

PAPER = ua.ArmModel.paper_toml()

# (row id, replaced, replacement, field named, value fragment)
TOML_ROWS = [
    ("toml_nan_dh", "dh = { alpha = 0.0, a = 0.758, d = 0.0 }", "dh = { alpha = 0.0, a = nan, d = 0.0 }", "joint[2].dh.a", "NaN"),
    ("toml_inf_gravity", "gravity = [0.0, 0.0, -9.7988]", "gravity = [0.0, 0.0, -inf]", "gravity[2]", "inf"),
    ("toml_nan_com", "com = [0.3186, 0.0, 0.0017]", "com = [0.3186, nan, 0.0017]", "joint[1].link.com[1]", "NaN"),
    ("toml_inf_current", "current = [0.0, 0.0, 0.0]", "current = [inf, 0.0, 0.0]", "water.current[0]", "inf"),
    ("toml_nan_rpy", 'dh = { alpha = 0.0, a = 0.0, d = 0.0 }   # α_{i-1} = 0°\narmature = 4.3',
     'origin = { xyz = [0, 0, 0], rpy = [0, nan, 0] }\narmature = 4.3', "joint[0].origin.rpy[1]", "NaN"),
    ("toml_extra_com_element", "com = [0.3186, 0.0, 0.0017]", "com = [0.3186, 0.0, 0.0017, 5.0]", "joint[1].link.com", "5.0"),
    ("toml_extra_gravity_element", "gravity = [0.0, 0.0, -9.7988]", "gravity = [0.0, 0.0, -9.7988, 1.0]", "gravity", "1.0"),
    ("toml_extra_friction_element", "coulomb = [42.0, -0.001]", "coulomb = [42.0, -0.001, 3.0]", "joint[0].friction.coulomb", "3.0"),
    ("toml_missing_inertia_element", "inertia = [0.0338, 0.0, 0.0, 0.0306, 0.0, 0.0223]", "inertia = [0.0338, 0.0, 0.0, 0.0306, 0.0]", "joint[0].link.inertia", "0.0306"),
    ("toml_friction_valid_nowhere", "coulomb = [42.0, -0.001]", "coulomb = [-42.0, 0.0]", "joint[0].friction", "-42"),
]


@pytest.mark.parametrize("row, old, new, field, value", TOML_ROWS, ids=[r[0] for r in TOML_ROWS])
def test_bad_toml(row: str, old: str, new: str, field: str, value: str) -> None:
    assert old in PAPER
    text = PAPER.replace(old, new, 1)
    with pytest.raises(errors.ConfigError) as e:
        ua.ArmModel.from_toml_string(text, name=f"{row}.toml")
    assert e.value.file == f"{row}.toml"
    assert e.value.field == field, str(e.value)
    assert value in e.value.value, str(e.value)


# ---------------------------------------------------------------- calls


def _sim(temperature=None):
    return ua.Simulator(ARM, temperature=temperature) if temperature is not None else ua.Simulator(ARM)


def _reset_sim():
    s = ua.Simulator(ARM)
    s.reset(seed=0)
    return s


TRAJ = ua.FourierTrajectory.paper_excitation()

# (row id, call, exception class, fragments of the message; the first names the argument)
CALL_ROWS = [
    # Resources: refused before allocating.
    ("identification_duration_1e12", lambda: generate_identification_data(ARM, TRAJ, duration=1e12), errors.InvalidParameterError, ["duration", "1024 MiB"]),
    ("identification_sample_period_1e-12", lambda: generate_identification_data(ARM, TRAJ, sample_period=1e-12), errors.InvalidParameterError, ["sample_period", "1024 MiB"]),
    # Temperature: outside the friction law's valid range [−80.95, 66.09] °C.
    ("inverse_dynamics_66.1C", lambda: ARM.inverse_dynamics(Z, ONE, Z, temperature=66.1), errors.InvalidParameterError, ["temperature", "66.0870"]),
    ("inverse_dynamics_80C", lambda: ARM.inverse_dynamics(Z, ONE, Z, temperature=80.0), errors.InvalidParameterError, ["temperature", "80 °C"]),
    ("inverse_dynamics_below_absolute_zero", lambda: ARM.inverse_dynamics(Z, ONE, Z, temperature=-300.0), errors.InvalidParameterError, ["temperature"]),
    ("inverse_dynamics_nan_C", lambda: ARM.inverse_dynamics(Z, ONE, Z, temperature=float("nan")), errors.InvalidParameterError, ["temperature"]),
    ("inverse_dynamics_inf_C", lambda: ARM.inverse_dynamics(Z, ONE, Z, temperature=float("inf")), errors.InvalidParameterError, ["temperature"]),
    ("forward_dynamics_80C", lambda: ARM.forward_dynamics(Z, ONE, Z, temperature=80.0), errors.InvalidParameterError, ["temperature"]),
    ("torque_breakdown_80C", lambda: ARM.torque_breakdown(Z, ONE, Z, temperature=80.0), errors.InvalidParameterError, ["temperature"]),
    ("nonlinear_effects_80C", lambda: ARM.nonlinear_effects(Z, ONE, temperature=80.0), errors.InvalidParameterError, ["temperature"]),
    ("friction_torque_80C", lambda: ARM.friction_torque(ONE, temperature=80.0), errors.InvalidParameterError, ["temperature"]),
    ("batched_inverse_dynamics_80C", lambda: ARM.inverse_dynamics(np.zeros((3, 6)), Z, Z, temperature=80.0), errors.InvalidParameterError, ["temperature"]),
    ("simulator_constant_80C", lambda: _sim(80.0), errors.InvalidParameterError, ["temperature", "80 °C"]),
    ("simulator_schedule_to_70C", lambda: _sim(ua.TemperatureSchedule.linear(15.0, 70.0, 10.0)), errors.InvalidParameterError, ["temperature schedule end", "70 °C"]),
    ("simulator_schedule_from_-100C", lambda: _sim(ua.TemperatureSchedule.linear(-100.0, 20.0, 10.0)), errors.InvalidParameterError, ["temperature schedule start"]),
    ("identification_90C", lambda: generate_identification_data(ARM, TRAJ, temperature=90.0), errors.InvalidParameterError, ["temperature", "90 °C"]),
    # Non-finite results from finite inputs.
    ("inverse_dynamics_qd_1e300", lambda: ARM.inverse_dynamics(Z, np.full(6, 1e300), Z), errors.NonFiniteError, ["inverse_dynamics", "result"]),
    ("torque_breakdown_qd_1e300", lambda: ARM.torque_breakdown(Z, np.full(6, 1e300), Z), errors.NonFiniteError, ["torque_breakdown"]),
    ("forward_dynamics_qd_1e300", lambda: ARM.forward_dynamics(Z, np.full(6, 1e300), Z), errors.NonFiniteError, ["forward_dynamics"]),
    ("nonlinear_effects_qd_1e300", lambda: ARM.nonlinear_effects(Z, np.full(6, 1e300)), errors.NonFiniteError, ["nonlinear_effects"]),
    ("batched_inverse_dynamics_qd_1e300", lambda: ARM.inverse_dynamics(np.zeros((4, 6)), np.vstack([np.zeros((3, 6)), np.full(6, 1e300)]), Z), errors.NonFiniteError, ["row 3"]),
    ("current_1e300", lambda: ARM.with_current([1e300, 0.0, 0.0]).inverse_dynamics(Z, ONE, Z), errors.NonFiniteError, ["inverse_dynamics"]),
    ("drag_scale_nan", lambda: ARM.scaled(ONE, ONE, drag_scale=float("nan")), errors.InvalidParameterError, ["drag_scale", "NaN"]),
    ("drag_scale_inf", lambda: ARM.scaled(ONE, ONE, drag_scale=float("inf")), errors.InvalidParameterError, ["drag_scale", "inf"]),
    ("added_mass_scale_nan", lambda: ARM.scaled(ONE, ONE, added_mass_scale=float("nan")), errors.InvalidParameterError, ["added_mass_scale"]),
    ("mass_scale_negative", lambda: ARM.scaled(-ONE, ONE), errors.InvalidParameterError, ["mass_scale", "-1"]),
    ("with_current_nan", lambda: ARM.with_current([float("nan"), 0.0, 0.0]), errors.NonFiniteError, ["current"]),
    # Messages name the argument (PyO3's own named none).
    ("temperature_str", lambda: ARM.inverse_dynamics(Z, Z, Z, temperature="hot"), errors.InputTypeError, ["temperature: expected a real number", "'hot'"]),
    ("from_urdf_path_int", lambda: ua.ArmModel.from_urdf(3), errors.InputTypeError, ["path: expected a path", "int 3"]),
    ("from_file_path_none", lambda: ua.ArmModel.from_file(None), errors.InputTypeError, ["path: expected a path"]),
    ("from_urdf_gravity_len2", lambda: ua.ArmModel.from_urdf("x.urdf", gravity=(0.0, -9.8)), errors.ShapeError, ["gravity: expected 3 real numbers"]),
    ("from_urdf_gravity_nan", lambda: ua.ArmModel.from_urdf("x.urdf", gravity=(0.0, 0.0, float("nan"))), errors.NonFiniteError, ["gravity"]),
    ("from_urdf_water_density_str", lambda: ua.ArmModel.from_urdf("x.urdf", water_density="sea"), errors.InputTypeError, ["water_density"]),
    ("from_toml_string_text_int", lambda: ua.ArmModel.from_toml_string(5), errors.InputTypeError, ["text: expected a str"]),
    ("with_dt_str", lambda: ARM.with_dt("1ms"), errors.InputTypeError, ["dt: expected a real number"]),
    ("with_effects_drag_int", lambda: ARM.with_effects(drag=1), errors.InputTypeError, ["drag: expected a bool"]),
    ("simulator_integrator_int", lambda: ua.Simulator(ARM, integrator=4), errors.InputTypeError, ["integrator: expected a str"]),
    ("simulator_temperature_str", lambda: ua.Simulator(ARM, temperature="warm"), errors.InputTypeError, ["temperature"]),
    ("reset_seed_negative", lambda: _sim().reset(seed=-1), errors.InvalidParameterError, ["seed: expected an integer seed in [0, 2**64 - 1]", "-1"]),
    ("reset_seed_2_64", lambda: _sim().reset(seed=2**64), errors.InvalidParameterError, ["seed", "18446744073709551616"]),
    ("reset_seed_float", lambda: _sim().reset(seed=1.5), errors.InputTypeError, ["seed"]),
    ("schedule_start_str", lambda: ua.TemperatureSchedule.linear("cold", 20.0, 1.0), errors.InputTypeError, ["start: expected a real number"]),
    ("disturbance_hold_str", lambda: ua.Disturbance.held(ONE, hold="1s"), errors.InputTypeError, ["hold"]),
    ("disturbance_mask_int", lambda: ua.Disturbance.gaussian(ONE, mask=3), errors.InputTypeError, ["mask: expected a sequence of bools"]),
    ("identification_seed_negative", lambda: generate_identification_data(ARM, TRAJ, seed=-3), errors.InvalidParameterError, ["seed"]),
    ("identify_stride_negative", lambda: identify(ARM, np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)), stride=-1), errors.InvalidParameterError, ["stride"]),
    ("fourier_base_frequency_str", lambda: ua.FourierTrajectory(np.zeros((1, 6)), np.zeros((1, 6)), Z, "fast"), errors.InputTypeError, ["base_frequency"]),
    # Complex inputs are refused, never truncated.
    ("complex_q_array", lambda: ARM.inverse_dynamics(Z + 1j, Z, Z), errors.InputTypeError, ["q: ", "complex"]),
    ("complex_q_list", lambda: ARM.mass_matrix([1j] * 6), errors.InputTypeError, ["q: ", "complex"]),
    ("complex_temperature", lambda: ARM.inverse_dynamics(Z, Z, Z, temperature=1 + 2j), errors.InputTypeError, ["temperature", "complex"]),
    ("complex_numpy_temperature", lambda: ARM.inverse_dynamics(Z, Z, Z, temperature=np.complex128(20)), errors.InputTypeError, ["temperature", "complex"]),
    ("complex_tau_step", lambda: _reset_sim().step(Z + 0j), errors.InputTypeError, ["tau", "complex"]),
    ("complex_taus_rollout", lambda: _reset_sim().rollout(np.zeros((3, 6), complex)), errors.InputTypeError, ["taus", "complex"]),
    ("complex_gravity", lambda: ua.ArmModel.from_urdf("x.urdf", gravity=(0, 0, -9.8j)), errors.InputTypeError, ["gravity", "complex"]),
    ("complex_batch_qd", lambda: ARM.forward_dynamics(np.zeros((2, 6)), np.zeros((2, 6), complex), Z), errors.InputTypeError, ["qd", "complex"]),
    ("string_array_q", lambda: ARM.inverse_dynamics(["1.0"] * 6, Z, Z), errors.InputTypeError, ["q: ", "dtype"]),
    ("bool_temperature", lambda: ARM.inverse_dynamics(Z, Z, Z, temperature=True), errors.InputTypeError, ["temperature"]),
    # A Simulator that was never reset.
    ("simulator_step_before_reset", lambda: _sim().step(Z), errors.StateError, ["step() called before reset()"]),
    ("simulator_rollout_before_reset", lambda: _sim().rollout(np.zeros((2, 6))), errors.StateError, ["rollout() called before reset()"]),
    ("simulator_breakdown_before_reset", lambda: _sim().breakdown(), errors.StateError, ["breakdown() called before reset()"]),
    # Batches.
    ("batch_rows_disagree", lambda: ARM.inverse_dynamics(np.zeros((3, 6)), np.zeros((4, 6)), Z), errors.InvalidParameterError, ["qd", "as many rows as q (3)"]),
    ("batch_wrong_columns", lambda: ARM.mass_matrix(np.zeros((3, 5))), errors.ShapeError, ["q columns", "expected length 6, got 5"]),
    ("batch_3d", lambda: ARM.forward_dynamics(np.zeros((2, 3, 6)), Z, Z), errors.InvalidParameterError, ["q", "(N, 6)"]),
    ("batch_nan_row", lambda: ARM.inverse_dynamics(np.vstack([Z, Z + np.nan]), Z, Z), errors.NonFiniteError, ["q[1][0] is NaN"]),
]


@pytest.mark.parametrize("row, call, cls, fragments", CALL_ROWS, ids=[r[0] for r in CALL_ROWS])
def test_bad_call(row: str, call, cls: type[Exception], fragments: list[str]) -> None:
    with pytest.raises(cls) as e:
        call()
    assert type(e.value).__module__ == "underwater_arm.errors", type(e.value)
    for f in fragments:
        assert f in str(e.value), (f, str(e.value))


def test_named_type_errors_are_also_type_errors_and_carry_the_name() -> None:
    with pytest.raises(TypeError) as e:
        ARM.inverse_dynamics(Z, Z, Z, temperature="hot")
    assert isinstance(e.value, errors.InputError)
    assert (e.value.name, e.value.expected) == ("temperature", "a real number (float or int)")


def test_temperature_range_matches_the_coefficients_and_its_ends_are_finite() -> None:
    lo, hi = ARM.valid_temperature_range
    # Table 1: joint 1's viscous gain 0.51 + 0.0063 K and joints 1–2's exponent 15.2 − 0.23 K.
    assert lo == pytest.approx(-0.51 / 0.0063, rel=1e-12)
    assert hi == pytest.approx(15.2 / 0.23, rel=1e-12)
    for k in (lo, hi):
        for qd in (0.0, 1e-300, 1e-9, 0.5, 2.9):
            assert np.all(np.isfinite(ARM.friction_torque(np.full(6, qd), temperature=k)))
            assert np.all(np.isfinite(ARM.inverse_dynamics(Z, np.full(6, qd), Z, temperature=k)))
    # Friction off does not lift the range (it is the coefficients'), nor does a dry copy.
    assert ARM.dry(friction=False).valid_temperature_range == (lo, hi)


def test_env_refuses_temperatures_outside_the_range_and_randomised_friction_keeps_it() -> None:
    import gymnasium as gym

    with pytest.raises(errors.InvalidParameterError, match="temperature"):
        gym.make("UnderwaterArm-v0", temperature=80.0)
    with pytest.raises(errors.InvalidParameterError, match="temperature schedule end"):
        gym.make("UnderwaterArm-v0", temperature=ua.TemperatureSchedule.linear(15.0, 67.0, 10.0))
    # At the range's top, with friction factors drawn from [0, 2], the env stays finite.
    env = gym.make("UnderwaterArm-v0", temperature=ARM.valid_temperature_range[1], domain_randomization={"friction": (0.0, 2.0)})
    for seed in range(3):
        env.reset(seed=seed)
        for _ in range(20):
            obs, r, term, trunc, info = env.step(np.zeros(6, dtype=np.float32))
            assert np.all(np.isfinite(obs)) and np.isfinite(r)
