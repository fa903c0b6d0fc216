"""The Python API of the core: errors, effect switches, breakdown, simulator, URDF options."""

from __future__ import annotations

import math

import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm import errors

Q_C = np.deg2rad([0, 30, -60, -60, -90, 0])


def test_bad_shapes_and_values_raise_typed_errors_naming_the_value(paper):
    z = np.zeros(6)
    with pytest.raises(errors.ShapeError, match=r"q: expected length 6, got 5") as e:
        paper.inverse_dynamics(np.zeros(5), z, z)
    assert (e.value.name, e.value.expected, e.value.got) == ("q", 6, 5)
    assert isinstance(e.value, ValueError)
    bad = z.copy()
    bad[2] = np.nan
    with pytest.raises(errors.NonFiniteError, match=r"qd\[2\] is NaN") as e:
        paper.inverse_dynamics(z, bad, z)
    assert e.value.index == 2
    with pytest.raises(errors.InvalidParameterError, match=r"shape \(6,\) or \(N, 6\)"):
        paper.mass_matrix(np.zeros((2, 3, 6)))
    with pytest.raises(errors.InputTypeError, match="q: expected an array-like of real numbers"):
        paper.mass_matrix("not an array")
    with pytest.raises(errors.InvalidParameterError, match="temperature"):
        paper.inverse_dynamics(z, z, z, temperature=float("inf"))
    # lists work as well as arrays
    np.testing.assert_array_equal(paper.generalized_gravity(list(Q_C)), paper.generalized_gravity(Q_C))


def test_model_file_errors_name_file_field_and_value(tmp_path):
    good = ua.ArmModel.paper_toml()
    p = tmp_path / "arm.toml"
    p.write_text(good.replace("mass = 12.1", "mass = -12.1"))
    with pytest.raises(errors.ConfigError) as e:
        ua.ArmModel.from_file(str(p))
    assert e.value.file == str(p) and e.value.field == "joint[1].link.mass" and e.value.value == "-12.1"
    p.write_text(good.replace("mass = 12.1", 'mass = "heavy"'))
    with pytest.raises(errors.ConfigError, match="arm.toml") as e:
        ua.ArmModel.from_file(str(p))
    assert e.value.field == "joint[1].link.mass" and "heavy" in e.value.value
    p.write_text(good.replace("armature = 4.3", "armatur = 4.3", 1))
    with pytest.raises(errors.ConfigError, match="armatur"):
        ua.ArmModel.from_file(str(p))
    with pytest.raises(errors.ArmFileError) as e:
        ua.ArmModel.from_file(str(tmp_path / "missing.toml"))
    assert isinstance(e.value, OSError) and e.value.path.endswith("missing.toml")
    (tmp_path / "bad.urdf").write_text("<robot><link name='a'/><joint name='j' type='prismatic'><parent link='a'/><child link='b'/></joint><link name='b'/></robot>")
    with pytest.raises(errors.UrdfError, match="prismatic"):
        ua.ArmModel.from_urdf(str(tmp_path / "bad.urdf"))


def test_paper_file_round_trips_through_from_file(tmp_path, paper):
    p = tmp_path / "paper.toml"
    p.write_text(ua.ArmModel.paper_toml())
    again = ua.ArmModel.from_file(str(p))
    q, v, a = np.random.default_rng(0).uniform(-1, 1, (3, 6))
    np.testing.assert_array_equal(again.inverse_dynamics(q, v, a), paper.inverse_dynamics(q, v, a))


def test_breakdown_sums_and_effect_switches_remove_their_terms(paper):
    q, v, a = np.random.default_rng(1).uniform(-1, 1, (3, 6))
    parts = paper.torque_breakdown(q, v, a, temperature=30.0)
    assert set(parts) == {"rigid_body", "rotor", "friction", "drag", "added_mass", "buoyancy"}
    np.testing.assert_allclose(sum(parts.values()), paper.inverse_dynamics(q, v, a, 30.0), rtol=1e-13, atol=1e-12)
    dry = paper.with_effects(hydrodynamics=False, buoyancy=False)
    np.testing.assert_allclose(
        paper.inverse_dynamics(q, v, a, 30.0) - dry.inverse_dynamics(q, v, a, 30.0),
        parts["drag"] + parts["added_mass"] + parts["buoyancy"],
        atol=1e-10,
    )
    nofric = paper.with_effects(friction=False)
    np.testing.assert_allclose(paper.inverse_dynamics(q, v, a, 30.0) - nofric.inverse_dynamics(q, v, a, 30.0), parts["friction"], atol=1e-10)
    assert dry.effects == {"drag": False, "added_mass": False, "buoyancy": False, "friction": True}
    assert paper.dry(friction=False).effects["friction"] is False


def test_friction_law_and_thermal_drift_match_eqs_14_to_17(paper):
    # Joint 3 at 1.36 rad/s (docs/model.md §9: its friction changes by about 8 N·m from 15 to 35 °C).
    def law(v, k, fc, fv, dl):
        return ((fc[0] + fc[1] * k) + (fv[0] + fv[1] * k) * abs(v) ** (dl[0] + dl[1] * k)) * math.tanh(v / 0.02)

    qd = np.array([0.3, -0.8, 1.36, 0.0, 1.9, -0.05])
    for k in (15.0, 25.0, 35.0):
        f = paper.friction_torque(qd, temperature=k)
        assert f[2] == pytest.approx(law(1.36, k, (33.2, -0.006), (0.54, 0.0063), (13.2, -0.18)), rel=1e-12)
        assert f[1] == pytest.approx(law(-0.8, k, (42, -0.001), (0.56, 0.0058), (15.2, -0.23)), rel=1e-12)
    drift = paper.friction_torque(qd, 15.0)[2] - paper.friction_torque(qd, 35.0)[2]
    assert 5.0 < drift < 12.0


def test_simulator_is_deterministic_and_reports_state_disturbance_and_breakdown(paper):
    def run(seed):
        sim = ua.Simulator(paper, disturbance=ua.Disturbance.paper(), temperature=ua.TemperatureSchedule.linear(15, 35, 10.0))
        sim.reset(seed=seed, q=Q_C)
        g = paper.generalized_gravity(Q_C)
        out = [sim.step(g)["q"] for _ in range(200)]
        return np.array(out), sim

    a, sim = run(3)
    b, _ = run(3)
    c, _ = run(4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert sim.time == pytest.approx(0.2) and sim.temperature == pytest.approx(15.4)
    parts = sim.breakdown()
    np.testing.assert_allclose(sum(parts.values()), sim.tau_applied + sim.disturbance, rtol=1e-10, atol=1e-9)


def test_rollout_equals_the_steps_one_by_one_in_any_input_layout(paper):
    # Simulator.rollout copies C-ordered float64 torques at once and hands its outputs to numpy
    # without copying them; every other layout is read element by element. Each must give the
    # states that step() gives, bit for bit.
    rng = np.random.default_rng(3)
    taus = rng.uniform(-20.0, 20.0, (257, 6))
    sim = ua.Simulator(paper, disturbance=ua.Disturbance.paper())
    sim.reset(seed=5, q=Q_C)
    want_q, want_qd = [], []
    for tau in taus:
        state = sim.step(tau)
        want_q.append(state["q"])
        want_qd.append(state["qd"])
    wide = np.zeros((257, 12))
    wide[:, ::2] = taus
    for layout in (taus, np.asfortranarray(taus), wide[:, ::2], taus.tolist()):
        sim.reset(seed=5, q=Q_C)
        q, qd = sim.rollout(layout)
        assert q.shape == qd.shape == (257, 6) and q.flags.c_contiguous
        assert np.array_equal(q, np.array(want_q)) and np.array_equal(qd, np.array(want_qd))
    sim.reset(seed=5, q=Q_C)
    q, qd = sim.rollout(np.zeros((0, 6)))
    assert q.shape == qd.shape == (0, 6)
    bad = taus.copy()
    bad[4, 2] = np.inf
    with pytest.raises(errors.NonFiniteError, match="taus"):
        sim.rollout(bad)


def test_gaussian_disturbance_has_the_papers_standard_deviations(paper):
    sim = ua.Simulator(paper, disturbance=ua.Disturbance.paper())
    sim.reset(seed=11, q=Q_C)
    g = paper.generalized_gravity(Q_C)
    d = []
    for _ in range(4000):
        sim.step(g)
        d.append(sim.disturbance)
    d = np.array(d)
    np.testing.assert_allclose(d.std(axis=0), [5, 20, 15, 10, 8, 5], rtol=0.05)
    assert np.all(np.abs(d.mean(axis=0)) < 0.1 * np.array([5, 20, 15, 10, 8, 5]))
    masked = ua.Simulator(paper, disturbance=ua.Disturbance.gaussian([5, 20, 15, 10, 8, 5], mask=[True, False, True, False, True, False]))
    masked.reset(seed=1, q=Q_C)
    masked.step(g)
    assert np.all(masked.disturbance[1::2] == 0) and np.all(masked.disturbance[0::2] != 0)


def test_divergence_raises_then_refuses_to_step(paper):
    sim = ua.Simulator(paper.with_effects(friction=False))
    sim.reset(seed=0)
    with pytest.raises(errors.DivergenceError, match="diverged"):
        for _ in range(5000):
            sim.step([0, 0, 0, 0, 0, 60.0])
    assert np.all(np.isfinite(sim.q))
    with pytest.raises(errors.StateError, match="reset"):
        sim.step(np.zeros(6))
    sim.reset(seed=0)
    sim.step(np.zeros(6))


URDF_ONE_LINK = """<?xml version="1.0"?>
<robot name="stick">
  <link name="base"/>
  <link name="stick">
    <inertial><origin xyz="0.35 0 0"/><mass value="2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/></inertial>
    <collision><origin xyz="0.35 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.06" length="0.7"/></geometry></collision>
  </link>
  <joint name="j" type="revolute"><parent link="base"/><child link="stick"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="5"/></joint>
</robot>
"""


def test_urdf_collision_cylinder_gives_closed_form_drag_and_added_inertia(tmp_path):
    # docs/model.md §6 closed forms for a link rotating about its end: ½ρ C_D D ω|ω| L⁴/4, ρ C_A A L³/3.
    p = tmp_path / "stick.urdf"
    p.write_text(URDF_ONE_LINK)
    air = ua.ArmModel.from_urdf(str(p))
    wet = ua.ArmModel.from_urdf(str(p), water_density=1000.0, cylinders_from_collision=True, drag_coefficient=1.1, added_mass_coefficient=0.9)
    L, D = 0.7, 0.12
    for w in (-1.5, 0.7):
        parts = wet.torque_breakdown([0.2], [w], [0.0])
        assert parts["drag"][0] == pytest.approx(0.5 * 1000 * 1.1 * D * w * abs(w) * L**4 / 4, rel=1e-8)
    added = wet.mass_matrix([0.2])[0, 0] - air.mass_matrix([0.2])[0, 0]
    assert added == pytest.approx(1000 * 0.9 * math.pi * 0.06**2 * L**3 / 3, rel=1e-8)
    assert air.mass_matrix([0.0])[0, 0] == pytest.approx(0.08 + 2 * 0.35**2, rel=1e-12)


def test_frame_positions_are_the_dh_chain(paper):
    pos = paper.frame_positions(np.zeros(6))
    # Stretched horizontally at q = 0 (docs/model.md §2): joint 4 at x = 0.758 + 0.3615.
    np.testing.assert_allclose(pos[4], [0.758 + 0.3615, -0.1474, 0.0], atol=1e-12)
