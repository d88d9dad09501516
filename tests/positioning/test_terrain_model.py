"""The terrain model's solve scales with the site (structure, not timing: that is
``benchmarks/bench_scale.py``), and its faster solves give the direct solve's answer."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from processing.positioning._sparse_order import SymmetricFactor, nested_dissection
from processing.positioning._terrain_model import fit_terrain


def lawnmower_site(size, step=0.05, spacing=0.5):
    """A square site of ``size`` m driven back and forth, on a gently rolling ground."""
    along = np.arange(0.0, size, step)
    passes = int(size / spacing)
    e = np.concatenate([along if k % 2 == 0 else along[::-1] for k in range(passes)])
    n = np.repeat(np.arange(passes) * spacing, along.size)
    u = 0.02 * np.sin(e / 3) + 0.03 * np.cos(n / 4)
    t = np.arange(e.size) * 0.05
    seg = np.repeat(np.arange(passes), along.size)
    return e, n, u, t, seg, np.ones(e.size, bool)


def fit(size, wander=None):
    return fit_terrain(*lawnmower_site(size), reach=0.56, spacing=0.25, wander=wander)[0]


def test_factor_fill_per_unknown_grows_like_a_logarithm():
    """Doubling the site's side (4× the coefficients) must not double the fill per unknown.

    A nested dissection keeps the fill near n·log n on a grid (here ×1.36 per unknown);
    the COLAMD ordering used before grew like a band, ≈ √n (×1.66 here: fails)."""
    small, large = fit(20.0), fit(40.0)
    per_small = small.factor.fill / small.coef.size
    per_large = large.factor.fill / large.coef.size
    assert large.coef.size > 3.5 * small.coef.size
    assert per_large < 1.5 * per_small


def test_two_factorisations_per_fit_whatever_the_refits():
    """The median fit and the final fit are factorised; the four refits between are not."""
    site = fit(10.0, wander=(0.03, 30.0))
    assert site.factorisations == 2
    assert site.factor is not None  # the final fit's: the posterior covariance needs it


def test_fast_solves_match_direct_ones(monkeypatch):
    """The refits by conjugate gradients give the coefficients of refits factorised afresh
    (one iteration allowed: every fit falls back to its own factorisation), and the sparse
    forward substitution gives the variances of a dense inverse."""
    import processing.positioning._terrain_model as model

    e, n, u, t, seg, use = lawnmower_site(6.0)
    u = u + np.random.default_rng(3).normal(0, 0.005, u.size)
    args = (e, n, u, t, seg, use)
    options = {"reach": 0.56, "spacing": 0.25, "wander": (0.03, 30.0)}
    fast = fit_terrain(*args, **options)[0]
    monkeypatch.setattr(model, "_CG_MAXITER", 1)
    direct = fit_terrain(*args, **options)[0]
    assert direct.factorisations == 5
    scale = np.abs(direct.coef).max()
    np.testing.assert_allclose(fast.coef, direct.coef, rtol=0, atol=1e-8 * scale)
    rows = fast.design(e[::97], n[::97])
    width = fast.coef.size - fast.n_surface
    pad = sp.hstack([rows, sp.csr_array((rows.shape[0], width))]).toarray()
    inverse = np.linalg.inv(fast.factor.solve(np.eye(fast.coef.size)))  # the normal matrix
    variance = np.einsum("mp,pm->m", pad, np.linalg.solve(inverse, pad.T))
    np.testing.assert_allclose(fast.posterior_sd(rows), np.sqrt(variance), rtol=1e-7)


def test_nested_dissection_orders_a_wide_stencil_grid_with_less_fill_than_superlu():
    """On a 60 × 60 grid coupled 3 cells each way (the bicubic spline's stencil)."""
    k = 60
    offsets = [(di, dj) for di in range(-3, 4) for dj in range(-3, 4)]
    ii, jj = np.divmod(np.arange(k * k), k)
    rows, cols = [], []
    for di, dj in offsets:
        ok = (ii + di >= 0) & (ii + di < k) & (jj + dj >= 0) & (jj + dj < k)
        rows.append(np.flatnonzero(ok))
        cols.append((ii[ok] + di) * k + jj[ok] + dj)
    r, c = np.concatenate(rows), np.concatenate(cols)
    values = np.where(r == c, 60.0, -1.0)
    matrix = sp.csr_array((values, (r, c)), shape=(k * k, k * k))
    xy = np.column_stack([ii, jj]).astype(float)
    order = nested_dissection(matrix, xy)
    assert np.array_equal(np.sort(order), np.arange(k * k))
    factor = SymmetricFactor(matrix, xy)
    colamd = splu(sp.csc_matrix(matrix), permc_spec="COLAMD")
    assert factor.fill < 0.9 * colamd.nnz
    b = np.random.default_rng(0).standard_normal(k * k)
    np.testing.assert_allclose(matrix @ factor.solve(b), b, atol=1e-10)


@pytest.mark.parametrize("size", [8.0])
def test_results_are_deterministic(size):
    a, b = fit(size, wander=(0.03, 30.0)), fit(size, wander=(0.03, 30.0))
    assert np.array_equal(a.coef, b.coef)
