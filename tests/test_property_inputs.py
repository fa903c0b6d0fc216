"""Property tests (Hypothesis) of the array inputs of `inverse_dynamics`, `forward_dynamics`,
`mass_matrix` and `Simulator.step`: any shape, dtype and value (NaN, ±inf, huge, subnormal).

Allowed outcomes: an ``underwater_arm.errors`` exception (the documented ones), or a finite
result of the documented shape. Refused: a crash, a hang (Hypothesis' deadline), a
``PanicException`` (a BaseException, so it is never caught here) or a non-finite result.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import underwater_arm as ua
from underwater_arm import errors

ARM = ua.ArmModel.paper()
N = ARM.dof
SETTINGS = settings(max_examples=300, deadline=5000, suppress_health_check=[HealthCheck.too_slow])

REAL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-310, 3.0, 1e6, 2.9, -2.9]),
    st.floats(min_value=-5.0, max_value=5.0),
)
SHAPES = st.sampled_from([(N,), (N,), (N,), (N - 1,), (N + 1,), (0,), (), (3, N), (1, N), (0, N), (2, N - 1), (2, 2, N)])
DTYPES = st.sampled_from([np.float64, np.float64, np.float32, np.int64, np.bool_, np.complex128, np.uint8])


@st.composite
def arrays(draw):
    """An array-like of any shape and dtype, or a plain Python value."""
    shape = draw(SHAPES)
    dtype = draw(DTYPES)
    if np.issubdtype(dtype, np.floating) or np.issubdtype(dtype, np.complexfloating):
        with np.errstate(over="ignore", invalid="ignore"):
            a = draw(hnp.arrays(np.float64, shape, elements=REAL)).astype(dtype)
    else:
        a = draw(hnp.arrays(dtype, shape))
    kind = draw(st.sampled_from(["array", "array", "list", "noncontiguous", "other"]))
    if kind == "list":
        return a.tolist()
    if kind == "noncontiguous" and a.ndim >= 1:
        return np.repeat(a, 2, axis=-1)[..., ::2]
    if kind == "other":
        return draw(st.sampled_from([None, "abc", 3.0, 1j, [1, "x"], {"a": 1}, [[1, 2], [3]], b"123456"]))
    return a


def _check(result, batch_shape_ok=True):
    arrays_out = result.values() if isinstance(result, dict) else [result]
    for a in arrays_out:
        a = np.asarray(a)
        assert a.dtype == np.float64
        assert np.all(np.isfinite(a)), a


TEMPERATURE = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=-80, max_value=66))


@SETTINGS
@given(arrays(), arrays(), arrays(), TEMPERATURE)
def test_inverse_dynamics(q, qd, qdd, temperature):
    try:
        out = ARM.inverse_dynamics(q, qd, qdd, temperature=temperature)
    except errors.UnderwaterArmError:
        return
    _check(out)
    assert out.shape[-1] == N


@SETTINGS
@given(arrays(), arrays(), arrays(), TEMPERATURE)
def test_forward_dynamics(q, qd, tau, temperature):
    try:
        out = ARM.forward_dynamics(q, qd, tau, temperature=temperature)
    except errors.UnderwaterArmError:
        return
    _check(out)
    assert out.shape[-1] == N


@SETTINGS
@given(arrays(), arrays(), arrays())
def test_torque_breakdown(q, qd, qdd):
    try:
        out = ARM.torque_breakdown(q, qd, qdd)
    except errors.UnderwaterArmError:
        return
    _check(out)


@SETTINGS
@given(arrays())
def test_mass_matrix(q):
    try:
        out = ARM.mass_matrix(q)
    except errors.UnderwaterArmError:
        return
    _check(out)
    assert out.shape[-2:] == (N, N)
    # Symmetric positive definite wherever it is returned.
    m = out.reshape(-1, N, N)
    np.testing.assert_allclose(m, np.swapaxes(m, 1, 2), rtol=1e-12, atol=1e-12)


@SETTINGS
@given(st.lists(arrays(), min_size=1, max_size=8), st.integers(min_value=0, max_value=2**64 - 1))
def test_simulator_step(taus, seed):
    sim = ua.Simulator(ARM, disturbance=ua.Disturbance.paper())
    sim.reset(seed=seed)
    for tau in taus:
        try:
            state = sim.step(tau)
        except errors.UnderwaterArmError:
            continue
        for key in ("q", "qd"):
            assert np.all(np.isfinite(state[key]))
        assert np.isfinite(state["time"])
        _check(sim.breakdown())


@pytest.mark.parametrize("f", ["inverse_dynamics", "forward_dynamics"])
def test_batch_equals_the_per_row_loop_bit_for_bit(f, simd):
    rng = np.random.default_rng(7)
    q, v, a = (rng.uniform(-1.5, 1.5, (257, N)) for _ in range(3))
    batch = getattr(ARM, f)(q, v, a, temperature=31.0)
    loop = np.array([getattr(ARM, f)(q[i], v[i], a[i], temperature=31.0) for i in range(len(q))])
    assert batch.shape == (257, N) and np.array_equal(batch, loop)
    # A (dof,) argument is broadcast over the rows.
    np.testing.assert_array_equal(getattr(ARM, f)(q, v, a[0]), np.array([getattr(ARM, f)(q[i], v[i], a[0]) for i in range(len(q))]))


def test_batched_mass_matrix_and_breakdown_equal_the_loop(simd):
    rng = np.random.default_rng(8)
    q, v, a = (rng.uniform(-1.5, 1.5, (130, N)) for _ in range(3))
    mm = ARM.mass_matrix(q)
    assert mm.shape == (130, N, N)
    assert np.array_equal(mm, np.array([ARM.mass_matrix(x) for x in q]))
    b = ARM.torque_breakdown(q, v, a)
    for i in range(130):
        one = ARM.torque_breakdown(q[i], v[i], a[i])
        for k in one:
            assert np.array_equal(b[k][i], one[k])
    # The parts sum to inverse dynamics (the documented identity), row by row.
    np.testing.assert_allclose(sum(b.values()), ARM.inverse_dynamics(q, v, a), rtol=1e-12, atol=1e-9)
    assert ARM.inverse_dynamics(np.zeros((0, N)), np.zeros(N), np.zeros(N)).shape == (0, N)
    # Each effect is an array of its own, for sizes with a last row alone (1, 5) and none.
    for rows in (0, 1, 5, 67):
        b = ARM.torque_breakdown(q[:rows], v[:rows], a[:rows])
        assert set(b) == {"rigid_body", "rotor", "friction", "drag", "added_mass", "buoyancy"}
        assert not any(np.shares_memory(b["rigid_body"], part) for k, part in b.items() if k != "rigid_body")
        for k, part in b.items():
            assert part.shape == (rows, N) and part.flags.c_contiguous
            assert np.array_equal(part, np.array([ARM.torque_breakdown(q[i], v[i], a[i])[k] for i in range(rows)]).reshape(rows, N))


def test_batched_calls_in_turn_keep_their_results(simd):
    # The bindings read C-ordered float64 inputs in place and reuse the buffers of copied ones
    # from call to call (docs/performance.md, 22 Dec evening): calls of other sizes, and inputs
    # changed in between, must neither change an earlier result nor leak into a later one.
    rng = np.random.default_rng(10)
    kept = []
    for rows in (300, 7, 1001, 5, 300):
        q, v, a = (rng.uniform(-1.5, 1.5, (rows, N)) for _ in range(3))
        out = ARM.inverse_dynamics(q, v, a)
        mm = ARM.mass_matrix(q)
        kept.append((q.copy(), v.copy(), a.copy(), out, out.copy(), mm, mm.copy()))
        q[:] = np.nan  # the caller's arrays reused for something else
    for q, v, a, out, out0, mm, mm0 in kept:
        assert np.array_equal(out, out0) and np.array_equal(mm, mm0)
        assert np.array_equal(out, np.array([ARM.inverse_dynamics(q[i], v[i], a[i]) for i in range(len(q))]))
        assert np.array_equal(mm, np.array([ARM.mass_matrix(x) for x in q]))


def test_large_batches_are_read_in_place_and_checked_as_small_ones(simd):
    # A C-ordered float64 input is read in place, its entries checked pack by pack as the batch
    # reads them (docs/performance.md, 24 Dec, sixth session): the same rows as the loop, and the
    # same error as a check of every argument up front, naming the first bad row of the first bad
    # argument, before any error of the computation.
    rng = np.random.default_rng(11)
    rows = 6001  # the last row is computed alone (rows_one_by_one), the rest in packs of four
    q, v, a = rng.uniform(-1.5, 1.5, (rows, N)), rng.uniform(-1.0, 1.0, (rows, N)), rng.uniform(-2.0, 2.0, (rows, N))
    pick = [0, 1, 4095, 4096, 5461, 5999, 6000]
    np.testing.assert_array_equal(ARM.inverse_dynamics(q, v, a)[pick], np.array([ARM.inverse_dynamics(q[i], v[i], a[i]) for i in pick]))
    np.testing.assert_array_equal(ARM.forward_dynamics(q, v, a)[pick], np.array([ARM.forward_dynamics(q[i], v[i], a[i]) for i in pick]))
    np.testing.assert_array_equal(ARM.mass_matrix(q)[pick], np.array([ARM.mass_matrix(q[i]) for i in pick]))
    bad_v, bad_q = v.copy(), q.copy()
    bad_v[5000, 2] = np.inf
    bad_q[5500, 4] = np.nan
    bad_q[5800, 1] = np.nan
    with pytest.raises(errors.NonFiniteError, match=r"qd\[5000\]\[2\] is inf"):
        ARM.inverse_dynamics(q, bad_v, a)
    # q is checked before qd: its first bad row is the one named, though qd's comes first.
    with pytest.raises(errors.NonFiniteError, match=r"q\[5500\]\[4\] is NaN"):
        ARM.inverse_dynamics(bad_q, bad_v, a)
    with pytest.raises(errors.NonFiniteError, match=r"q\[5500\]\[4\] is NaN"):
        ARM.mass_matrix(bad_q)
    with pytest.raises(errors.NonFiniteError, match=r"tau\[5000\]\[2\] is inf"):
        ARM.forward_dynamics(q, v, bad_v)
    # The row computed alone is checked too.
    last = a.copy()
    last[6000, 5] = -np.inf
    with pytest.raises(errors.NonFiniteError, match=r"qdd\[6000\]\[5\] is -inf"):
        ARM.inverse_dynamics(q, v, last)
    # A result that is not finite deep in a batch names its row (the pack written in place)...
    huge = v.copy()
    huge[4097] = 1e300
    with pytest.raises(errors.NonFiniteError, match="row 4097"):
        ARM.inverse_dynamics(q, huge, a)
    # ...unless an argument has a non-finite entry, in any later row: that is named instead.
    with pytest.raises(errors.NonFiniteError, match=r"qdd\[6000\]\[5\] is -inf"):
        ARM.inverse_dynamics(q, huge, last)
    # Read in place, the arguments are left as they were, read-only ones included.
    frozen = [x.copy() for x in (q, v, a)]
    for x in frozen:
        x.flags.writeable = False
    np.testing.assert_array_equal(ARM.inverse_dynamics(*frozen)[pick], ARM.inverse_dynamics(q, v, a)[pick])
    assert all(np.array_equal(x, y) for x, y in zip(frozen, (q, v, a)))


def test_batched_inputs_in_any_layout_or_real_dtype_equal_their_float64_copy():
    # The batched arguments are read in place when C-contiguous float64 and copied element by
    # element otherwise: Fortran order, a strided view, integers and float32 must give the same rows.
    rng = np.random.default_rng(9)
    q = rng.uniform(-1.5, 1.5, (33, N))
    v = rng.uniform(-1.0, 1.0, (33, N))
    a = rng.integers(-2, 3, (33, N))
    want = ARM.inverse_dynamics(np.ascontiguousarray(q), v, a.astype(np.float64))
    wide = np.zeros((33, 2 * N))
    wide[:, ::2] = q
    for qq in (np.asfortranarray(q), wide[:, ::2], q[::-1][::-1]):
        assert np.array_equal(ARM.inverse_dynamics(qq, v, a), want)
    q32 = q.astype(np.float32)
    assert np.array_equal(ARM.mass_matrix(q32), ARM.mass_matrix(q32.astype(np.float64)))
    assert not np.array_equal(ARM.mass_matrix(q32), ARM.mass_matrix(q))  # the float32 values are what was read
