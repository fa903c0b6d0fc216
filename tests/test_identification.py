"""Identification (paper §4.2, docs/model.md §10): regressor against the independent RNEA, base
parameters, validation below the paper's per-joint figure, identified model file and
evaluation, excitation optimisation, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import underwater_arm as ua
from underwater_arm import identification as idn
from underwater_arm.errors import ConfigError, ShapeError, UnderwaterArmError


@pytest.fixture(scope="module")
def ident():
    return idn.paper_identified_model()


def test_regressor_times_true_parameters_is_dry_inverse_dynamics(paper, rng):
    dry = paper.dry(friction=False)
    delta = idn.true_parameters(paper)
    for _ in range(20):
        q, v, a = rng.uniform(-2, 2, (3, 6))
        h = idn.regressor(paper, q, v, a)
        assert h.shape == (6, 84)
        np.testing.assert_allclose(h @ delta, dry.inverse_dynamics(q, v, a), rtol=0, atol=1e-9)


def test_base_parameter_count_is_58(ident):
    # docs/model.md §10: 36 inertial + 4 rotor + 18 friction for our kinematics (the paper: 56).
    names = ident.base_parameters
    assert len(names) == 58
    assert sum(n.split(".")[1] in ("f_c", "f_1", "f_2") for n in names) == 18
    assert sum(n.endswith("I_motor") for n in names) == 4


def test_validation_error_below_the_papers_on_every_joint(ident):
    err = ident.validation_error
    assert err.shape == (6,)
    assert np.all(err < idn.PAPER_VALIDATION_ERROR), err


def test_validation_recomputed_from_fresh_data_matches(paper, ident):
    # An independent path: torques of the dry model (with the thermal friction law) along the
    # tracking trajectory against the identified model's prediction.
    tr = ua.FourierTrajectory.paper_tracking()
    dry = paper.dry()
    ts = np.arange(0, 10, 0.01)
    tau, tau_hat = [], []
    for t in ts:
        q, v, a = tr(t)
        tau.append(dry.inverse_dynamics(q, v, a, 25.0))
        tau_hat.append(ident.inverse_dynamics(q, v, a))
    tau, tau_hat = np.array(tau), np.array(tau_hat)
    rel = np.linalg.norm(tau - tau_hat, axis=0) / np.linalg.norm(tau, axis=0)
    np.testing.assert_allclose(rel, ident.validation_error, rtol=0.1, atol=2e-3)


def test_noisy_identification_still_below_paper():
    m = idn.paper_identified_model(seed=3, torque_noise=[2.0, 5.0, 2.0, 0.5, 0.3, 0.1])
    assert np.all(m.validation_error < idn.PAPER_VALIDATION_ERROR)
    # Same seed, same model; other seed, other model.
    assert np.array_equal(m.parameters, idn.paper_identified_model(seed=3, torque_noise=[2.0, 5.0, 2.0, 0.5, 0.3, 0.1]).parameters)
    assert not np.array_equal(m.parameters, idn.paper_identified_model(seed=4, torque_noise=[2.0, 5.0, 2.0, 0.5, 0.3, 0.1]).parameters)


def test_identified_mass_matrix_is_consistent_and_close_to_the_dry_one(paper, ident, rng):
    dry = paper.dry(friction=False)
    for _ in range(5):
        q = np.deg2rad([0, 30, -60, -60, -90, 0]) + rng.uniform(-0.5, 0.5, 6)
        m_hat = ident.mass_matrix(q)
        np.testing.assert_allclose(m_hat, m_hat.T, atol=1e-9)
        # Column i = τ̂(q, 0, e_i) − τ̂(q, 0, 0), the definition.
        z = np.zeros(6)
        for i in range(6):
            e = np.eye(6)[i]
            np.testing.assert_allclose(m_hat[:, i], ident.inverse_dynamics(q, z, e) - ident.inverse_dynamics(q, z, z), atol=1e-9)
        m = dry.mass_matrix(q)
        assert np.max(np.abs(m_hat - m)) < 0.05 * np.max(np.abs(m))


def test_file_round_trip(tmp_path, ident):
    p = tmp_path / "m.toml"
    ident.save(p)
    text = p.read_text()
    assert "base_parameters" in text and "parameters" in text
    back = idn.IdentifiedModel.load(p)
    assert np.array_equal(back.parameters, ident.parameters)
    q = np.full(6, 0.3)
    np.testing.assert_array_equal(back.inverse_dynamics(q, q, q), ident.inverse_dynamics(q, q, q))


def test_bad_inputs_raise_typed_errors(tmp_path, ident, paper):
    with pytest.raises(ShapeError):
        ident.inverse_dynamics(np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(UnderwaterArmError):
        ident.mass_matrix([np.nan] * 6)
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 3\n")
    with pytest.raises(ConfigError):
        idn.IdentifiedModel.load(bad)
    with pytest.raises(ValueError):
        idn.generate_identification_data(paper, ua.FourierTrajectory.paper_tracking(), torque_noise=[-1.0] * 6)


def test_excitation_optimisation_reports_progress_and_improves(paper):
    seen = []
    traj, cost, c0, hist = ua._core.optimise_excitation(paper, ua.FourierTrajectory.paper_excitation(), population=6, generations=3,
                                                        samples=60, progress=lambda g, c: seen.append((g, c)) or True)
    assert [g for g, _ in seen] == [0, 1, 2]
    assert cost <= c0 and np.all(np.diff(hist) <= 0)
    # The result respects the velocity limit it was optimised under (or is penalised above c0).
    ts = np.linspace(0, 10, 400)
    vmax = max(np.max(np.abs(traj(t)[1])) for t in ts)
    assert vmax <= 1.0 + 1e-6 or cost > c0


def test_cli_writes_a_loadable_model(tmp_path):
    out = tmp_path / "cli.toml"
    assert idn.main(["--output", str(out)]) == 0
    m = idn.IdentifiedModel.load(out)
    assert len(m.base_parameters) == 58
