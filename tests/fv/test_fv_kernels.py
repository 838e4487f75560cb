"""Each numba stencil against a plain-Python loop on random arrays."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from hybrid.fv import stencil_kernels as sk

NX, NY = 7, 5
DX, DY = 0.3, 0.2


@pytest.fixture
def fields():
    rng = np.random.default_rng(3)
    u = rng.standard_normal((NY + 2, NX + 3))
    v = rng.standard_normal((NY + 3, NX + 2))
    return u, v


def test_convection_u_matches_loops(fields):
    u, v = fields
    out = np.full_like(u, np.nan)
    sk.convection_u(u, v, DX, DY, out)
    for J in range(1, u.shape[0] - 1):
        for I in range(1, u.shape[1] - 1):
            ue, uw = (u[J, I] + u[J, I + 1]) / 2, (u[J, I - 1] + u[J, I]) / 2
            un, vn = (u[J, I] + u[J + 1, I]) / 2, (v[J + 1, I - 1] + v[J + 1, I]) / 2
            us, vs = (u[J - 1, I] + u[J, I]) / 2, (v[J, I - 1] + v[J, I]) / 2
            ref = (ue**2 - uw**2) / DX + (un * vn - us * vs) / DY
            assert out[J, I] == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_convection_v_matches_loops(fields):
    u, v = fields
    out = np.full_like(v, np.nan)
    sk.convection_v(u, v, DX, DY, out)
    for J in range(1, v.shape[0] - 1):
        for I in range(1, v.shape[1] - 1):
            ue, ve = (u[J - 1, I + 1] + u[J, I + 1]) / 2, (v[J, I] + v[J, I + 1]) / 2
            uw, vw = (u[J - 1, I] + u[J, I]) / 2, (v[J, I - 1] + v[J, I]) / 2
            vn, vs = (v[J, I] + v[J + 1, I]) / 2, (v[J - 1, I] + v[J, I]) / 2
            ref = (ue * ve - uw * vw) / DX + (vn**2 - vs**2) / DY
            assert out[J, I] == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_laplacian_divergence_vorticity_match_loops(fields):
    u, v = fields
    lap = np.full_like(u, np.nan)
    sk.laplacian(u, DX, DY, lap)
    div = np.empty((NY + 2, NX + 2))
    sk.divergence(u, v, DX, DY, div)
    vort = np.zeros((NY + 3, NX + 3))
    sk.vorticity_nodes(u, v, DX, DY, vort)
    for J in range(1, u.shape[0] - 1):
        for I in range(1, u.shape[1] - 1):
            ref = ((u[J, I - 1] - 2 * u[J, I] + u[J, I + 1]) / DX**2
                   + (u[J - 1, I] - 2 * u[J, I] + u[J + 1, I]) / DY**2)
            assert lap[J, I] == pytest.approx(ref, rel=1e-12)
    for J in range(NY + 2):
        for I in range(NX + 2):
            ref = (u[J, I + 1] - u[J, I]) / DX + (v[J + 1, I] - v[J, I]) / DY
            assert div[J, I] == pytest.approx(ref, rel=1e-12, abs=1e-12)
    for J in range(1, NY + 2):
        for I in range(1, NX + 2):
            ref = (v[J, I] - v[J, I - 1]) / DX - (u[J, I] - u[J - 1, I]) / DY
            assert vort[J, I] == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_gather_weighted_matches_numpy():
    rng = np.random.default_rng(4)
    values = rng.standard_normal(50)
    idx = rng.integers(0, 50, size=(20, 9))
    w = rng.random((20, 9))
    out = np.empty(20)
    sk.gather_weighted(values, idx, w, out)
    np.testing.assert_allclose(out, (w * values[idx]).sum(axis=1), rtol=1e-13)


def test_jacobi_pcg_solves_spd_system():
    n = 200
    rng = np.random.default_rng(5)
    lap = sp.diags([np.ones(n - 1), -2 * np.ones(n), np.ones(n - 1)], [-1, 0, 1], format="csr")
    a = (sp.identity(n) - 3.0 * lap).tocsr()
    b = rng.standard_normal(n)
    x = np.zeros(n)
    iterations, residual = sk.jacobi_pcg(a.indptr, a.indices, a.data, 1.0 / a.diagonal(), b, x, 1e-12, 1000)
    assert residual <= 1e-12
    assert 0 < iterations < n
    np.testing.assert_allclose(x, spla.spsolve(a.tocsc(), b), rtol=1e-9, atol=1e-11)


def _lagrange3(t):
    return [0.5 * t * (t - 1.0), 1.0 - t * t, 0.5 * t * (t + 1.0)]


def _biquadratic_reference(fi, fj, owned, now):
    """Plain-Python biquadratic value at fractional array index (fi, fj), or None."""
    ny, nx = now.shape
    ic = min(max(int(np.floor(fi + 0.5)), 1), nx - 2)
    jc = min(max(int(np.floor(fj + 0.5)), 1), ny - 2)
    wx, wy = _lagrange3(fi - ic), _lagrange3(fj - jc)
    total = 0.0
    for b in range(3):
        for a in range(3):
            if abs(wx[a] * wy[b]) > 1e-12 and not owned[jc - 1 + b, ic - 1 + a]:
                return None
            total += wx[a] * wy[b] * now[jc - 1 + b, ic - 1 + a]
    return total


def test_biquadratic_sampling_matches_loops_and_skips_what_it_does_not_own():
    rng = np.random.default_rng(5)
    now, old = rng.standard_normal((6, 8)), rng.standard_normal((6, 8))
    owned = rng.random((6, 8)) > 0.15
    n = 400
    fi, fj = rng.uniform(0, 7, n), rng.uniform(0, 5, n)
    x, y = fi * DX, fj * DY  # origin 0, so the index is x / dx
    for with_old, theta in ((False, 1.0), (True, 1.3)):
        values, done = np.full(n, np.nan), np.zeros(n, dtype=bool)
        served = sk.sample_owned_biquadratic(x, y, np.arange(n), 0.0, 0.0, 1.0 / DX, 1.0 / DY, owned, now,
                                             old if with_old else np.zeros((0, 0)), theta, 1e-12,
                                             values, done)
        assert served == done.sum() and 0 < served < n
        for k in range(n):
            ref = _biquadratic_reference(fi[k], fj[k], owned, now)
            if ref is not None and with_old:
                ref = theta * ref + (1 - theta) * _biquadratic_reference(fi[k], fj[k], owned, old)
            assert done[k] == (ref is not None)
            if ref is not None:
                assert values[k] == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_biquadratic_sampling_is_exact_on_quadratics_where_bilinear_is_not():
    rng = np.random.default_rng(9)
    J, I = np.mgrid[0:6, 0:8]
    X, Y = I * DX, J * DY
    field = 1.0 + 2.0 * X - Y + 0.7 * X * X - 1.3 * X * Y + 2.1 * Y * Y + 0.4 * X * X * Y * Y
    owned = np.ones_like(field, dtype=bool)
    n = 200
    x, y = rng.uniform(0, 7 * DX, n), rng.uniform(0, 5 * DY, n)
    exact = 1.0 + 2.0 * x - y + 0.7 * x * x - 1.3 * x * y + 2.1 * y * y + 0.4 * x * x * y * y
    got = {}
    for name, kernel in (("quadratic", sk.sample_owned_biquadratic), ("linear", sk.sample_owned_bilinear)):
        values, done = np.full(n, np.nan), np.zeros(n, dtype=bool)
        kernel(x, y, np.arange(n), 0.0, 0.0, 1.0 / DX, 1.0 / DY, owned, field, np.zeros((0, 0)), 1.0, 1e-12,
               values, done)
        assert done.all()
        got[name] = values
    np.testing.assert_allclose(got["quadratic"], exact, rtol=0, atol=1e-12)
    assert np.abs(got["linear"] - exact).max() > 1e-3
