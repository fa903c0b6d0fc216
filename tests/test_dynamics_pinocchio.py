"""Rigid-body dynamics against Pinocchio (PyPI ``pin``), an independent implementation.

The paper arm is rebuilt here in Pinocchio straight from the tables of docs/model.md §2–§3 (modified DH
placements composed as 4×4 products, Table 1 inertias converted from the origin to the COM
by the test itself); random URDF arms (rotated inertial frames, unaligned axes, fixed joints,
links without inertial) are loaded by both from the same file. Inverse dynamics, mass matrix,
gravity and forward dynamics must agree to 1e-10 relative.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import underwater_arm as ua

G = 9.7988
DH = [(0, 0, 0), (90, 0, 0), (0, 0.758, 0), (0, 0.3615, 0.1474), (90, 0, 0.0623), (90, 0, 0)]
ARMATURE = [4.3, 4.3, 3.2, 2.6, 1.3, 1.3]
MASS = [5.4, 12.1, 5.122, 3.011, 3.011, 6.2]
COM = [(0, -0.0105, -0.0093), (0.3186, 0, 0.0017), (0.137, 0, 0.002), (0, 0.0073, 0.0063), (0, 0.0073, -0.0063), (0, 0, -0.2019)]
# Table 1: (xx, xy, xz, yy, yz, zz) about the link frame origin (docs/model.md §3).
INERTIA_O = [
    (0.0338, 0, 0, 0.0306, 0, 0.0223),
    (0.0426, 0, -0.0162, 2.3345, 0, 2.3213),
    (0.0113, 0, -0.0036, 0.219, 0, 0.2167),
    (0.0082, 0, 0, 0.0051, 0, 0.0076),
    (0.0082, 0, 0, 0.0051, 0, 0.0076),
    (0.298, 0, 0, 0.2981, 0, 0.0067),
]
TOL = 1e-10


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def pinocchio_paper_arm():
    model = pin.Model()
    parent = 0
    for i, (alpha, a, d) in enumerate(DH):
        t = _rot_x(np.deg2rad(alpha)) @ _trans(a, 0, 0) @ _trans(0, 0, d)
        placement = pin.SE3(t[:3, :3], t[:3, 3])
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{i + 1}")
        xx, xy, xz, yy, yz, zz = INERTIA_O[i]
        i_o = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        c = np.array(COM[i], dtype=float)
        i_c = i_o - MASS[i] * (c @ c * np.eye(3) - np.outer(c, c))
        model.appendBodyToJoint(parent, pin.Inertia(MASS[i], c, i_c), pin.SE3.Identity())
    model.armature[:] = ARMATURE
    model.gravity = pin.Motion(np.array([0, 0, -G, 0, 0, 0]))
    return model


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300)


@pytest.fixture(scope="module")
def dry_paper():
    return ua.ArmModel.paper().with_effects(hydrodynamics=False, buoyancy=False, friction=False)


@pytest.fixture(scope="module")
def pin_paper():
    m = pinocchio_paper_arm()
    return m, m.createData()


def test_paper_arm_inverse_dynamics_matches_pinocchio(dry_paper, pin_paper, rng):
    pm, pd = pin_paper
    for _ in range(50):
        q, v, a = rng.uniform(-3, 3, (3, 6))
        assert rel(dry_paper.inverse_dynamics(q, v, a), pin.rnea(pm, pd, q, v, a)) <= TOL


def test_paper_arm_mass_matrix_gravity_forward_dynamics_match_pinocchio(dry_paper, pin_paper, rng):
    pm, pd = pin_paper
    for _ in range(50):
        q, v, tau = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6), rng.uniform(-200, 200, 6)
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert rel(dry_paper.mass_matrix(q), m_pin) <= TOL
        assert rel(dry_paper.generalized_gravity(q), pin.computeGeneralizedGravity(pm, pd, q)) <= TOL
        assert rel(dry_paper.nonlinear_effects(q, v), pin.nonLinearEffects(pm, pd, q, v)) <= TOL
        assert rel(dry_paper.forward_dynamics(q, v, tau), pin.aba(pm, pd, q, v, tau)) <= TOL


def test_paper_mass_matrix_diagonal_is_model_md_nominal(paper):
    # docs/model.md §11 quotes M̄ = [25, 26, 6, 3, 1.6, 1.3] at the working point (wet).
    m = paper.mass_matrix(np.deg2rad([0, 30, -60, -60, -90, 0]))
    np.testing.assert_allclose(np.diag(m), [25, 26, 6, 3, 1.6, 1.3], rtol=0.05)


# ---------------------------------------------------------------- random URDF arms


def _fmt(v):
    return " ".join(f"{x:.17g}" for x in v)


def random_urdf(rng, n_rev):
    """A serial URDF with n_rev revolute joints, random fixed joints between them, rotated
    joint and inertial origins, unaligned axes, and some links without <inertial>."""
    links, joints = ['<link name="base"/>'], []
    parent, k = "base", 0
    for i in range(n_rev):
        for _ in range(rng.integers(0, 2)):  # optional fixed joint before the revolute one
            name = f"fixed{k}"
            k += 1
            links.append(_link(rng, name, with_inertial=rng.random() < 0.6))
            joints.append(_joint(rng, f"jf{k}", "fixed", parent, name))
            parent = name
        name = f"link{i}"
        links.append(_link(rng, name, with_inertial=rng.random() < 0.85 or i == n_rev - 1))
        joints.append(_joint(rng, f"j{i}", "revolute", parent, name))
        parent = name
    if rng.random() < 0.5:  # a fixed tool at the tip
        links.append(_link(rng, "tool", with_inertial=True))
        joints.append(_joint(rng, "jtool", "fixed", parent, "tool"))
    return '<?xml version="1.0"?>\n<robot name="random">\n' + "\n".join(links + joints) + "\n</robot>\n"


def _link(rng, name, with_inertial):
    if not with_inertial:
        return f'<link name="{name}"/>'
    m = rng.uniform(0.5, 5)
    a = rng.normal(size=(3, 3))
    i = a @ a.T * 0.05 + np.eye(3) * 0.01
    return (
        f'<link name="{name}"><inertial><origin xyz="{_fmt(rng.uniform(-0.2, 0.2, 3))}" rpy="{_fmt(rng.uniform(-np.pi, np.pi, 3))}"/>'
        f'<mass value="{m:.17g}"/><inertia ixx="{i[0, 0]:.17g}" ixy="{i[0, 1]:.17g}" ixz="{i[0, 2]:.17g}" '
        f'iyy="{i[1, 1]:.17g}" iyz="{i[1, 2]:.17g}" izz="{i[2, 2]:.17g}"/></inertial></link>'
    )


def _joint(rng, name, kind, parent, child):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    lim = '<limit lower="-3" upper="3" effort="1000" velocity="10"/>' if kind == "revolute" else ""
    ax = f'<axis xyz="{_fmt(axis)}"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_fmt(rng.uniform(-0.5, 0.5, 3))}" rpy="{_fmt(rng.uniform(-np.pi, np.pi, 3))}"/>{ax}{lim}</joint>'
    )


@pytest.mark.parametrize("seed", range(8))
def test_random_urdf_arms_match_pinocchio(tmp_path, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    text = random_urdf(rng, n)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    ours = ua.ArmModel.from_urdf(str(path), gravity=(0.3, -0.2, -9.81)).with_effects(friction=False)
    pm = pin.buildModelFromXML(text)
    pm.gravity = pin.Motion(np.array([0.3, -0.2, -9.81, 0, 0, 0]))
    pd = pm.createData()
    assert ours.dof == pm.nv == n
    for _ in range(10):
        q, v, a = rng.uniform(-3, 3, (3, n))
        tau = rng.uniform(-50, 50, n)
        assert rel(ours.inverse_dynamics(q, v, a), pin.rnea(pm, pd, q, v, a)) <= TOL
        mp = pin.crba(pm, pd, q)
        mp = np.triu(mp) + np.triu(mp, 1).T
        assert rel(ours.mass_matrix(q), mp) <= TOL
        assert rel(ours.generalized_gravity(q), pin.computeGeneralizedGravity(pm, pd, q)) <= TOL
        assert rel(ours.forward_dynamics(q, v, tau), pin.aba(pm, pd, q, v, tau)) <= TOL
