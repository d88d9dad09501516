"""The ground surface fitted to the GPS heights of every pass: :func:`fit_terrain`.

One penalised least-squares problem, sparse, linear in the number of fixes::

    upward_i = S(easting_i, northing_i) + w(time_i) + noise_i

* ``S`` is a bicubic tensor-product B-spline (``scipy.interpolate.BSpline``) of the antenna
  heights (the mast adds a nearly constant h·cos(tilt) to the ground, which changes no
  slope to first order), with a thin-plate (second-difference) prior of curvature scale
  :data:`CURVATURE`, which fills the ground between passes.
* ``w`` is the GPS height's slow wander, a Gauss-Markov (Ornstein-Uhlenbeck) process of
  prior ``wander = (sigma, correlation_time)``, piecewise constant in time bins. Between
  passes a wander looks like a cross slope; what separates them is time: the turn joins
  the end of one pass to the start of the next within seconds, so the height step
  between them there is ground, while the wander may drift along a pass. Ground and
  wander are solved together, so their joint posterior covariance
  (:meth:`TerrainFit.posterior_sd`) carries that confounding into the uncertainties.
  Without time stamps the wander is not modelled; it stays in the residual, whose robust
  scale sets the noise level of the covariance and so inflates it.
* Fixes are first reduced to blocks of :data:`BLOCK_LENGTH` along the track (medians) and
  fitted; fixes more than :data:`REJECT_SIGMAS` robust standard deviations from that fit
  are rejected; the rest are reduced to block means and fitted again with Huber weights.

:mod:`processing.positioning._terrain_tilt` turns the surface into the cart's tilt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import scipy.sparse as sp
from numba import njit
from scipy.interpolate import BSpline
from scipy.ndimage import binary_dilation
from scipy.sparse.linalg import LinearOperator, cg

from .._validation import check_number
from ..errors import SurveyError
from ._sparse_order import SymmetricFactor

__all__ = [
    "BLOCK_LENGTH",
    "CURVATURE",
    "MAX_COEFFICIENTS",
    "REJECT_SIGMAS",
    "WANDER",
    "TerrainFit",
    "check_wander",
    "fit_terrain",
    "white_noise",
]

#: Length (m) along the track of a block of fixes reduced to one height.
BLOCK_LENGTH = 0.2
#: Curvature scale (1/m) of the ground prior: a second difference of the spline's
#: coefficients spaced d apart has prior standard deviation CURVATURE · d². Farm fields
#: and ranges curve by well under 1/m on the scale of a cart; smaller smooths more.
CURVATURE = 0.5
#: Prior of the GPS height wander: (standard deviation m, correlation time s). RTK heights
#: wander by a few centimetres over tens of seconds to minutes.
WANDER = (0.03, 30.0)
#: Fixes whose height is further than this many robust standard deviations from the
#: fitted surface are rejected (outliers, multipath, a dropped RTK fix).
REJECT_SIGMAS = 5.0
#: Most spline coefficients: beyond this the knot spacing grows (a survey of several
#: hectares), so the sparse solve stays within seconds and memory.
MAX_COEFFICIENTS = 60_000
#: Smallest height scale (m) a rejection is measured against: no GNSS height is better
#: than a few millimetres, so exact (simulated) heights reject nothing.
_FLOOR = 0.002
#: Huber constant for the blocks' weights in the second fit.
_HUBER = 2.0
#: Relative residual at which a refit's conjugate gradients stop: its coefficients then
#: match a direct solve's to rounding (a few 1e-9 of the heights), and stay deterministic.
_CG_RTOL = 1e-10
#: Most conjugate-gradient iterations of a refit before it is factorised instead.
_CG_MAXITER = 60


def _knots(lo, hi, spacing):
    """Uniform cubic knots covering [lo, hi] with three extra on each side."""
    n = max(int(np.ceil((hi - lo) / spacing)), 1)
    return lo + spacing * np.arange(-3, n + 4)


@dataclass(eq=False)
class _Grid:
    """Bicubic B-spline over a box, with only the coefficients near the data kept."""

    te: np.ndarray
    tn: np.ndarray
    keep: np.ndarray = field(default=None)  # column of each grid coefficient, -1 if dropped
    factorisations: int = 0  # of normal matrices over this grid (the fits share it)

    @property
    def shape(self):
        return self.te.size - 4, self.tn.size - 4

    def basis(self, e, n):
        """Kept columns and values of the 16 basis functions at points, each (m, 16)."""
        be = BSpline.design_matrix(np.clip(e, self.te[3], self.te[-4]), self.te, 3)
        bn = BSpline.design_matrix(np.clip(n, self.tn[3], self.tn[-4]), self.tn, 3)
        m = e.size
        ie, de = be.indices.reshape(m, 4), be.data.reshape(m, 4)
        jn, dn = bn.indices.reshape(m, 4), bn.data.reshape(m, 4)
        cols = (ie[:, :, None] * self.shape[1] + jn[:, None, :]).reshape(m, 16)
        vals = (de[:, :, None] * dn[:, None, :]).reshape(m, 16)
        if self.keep is not None:
            cols = self.keep[cols]
            vals = np.where(cols >= 0, vals, 0.0)
            cols = np.maximum(cols, 0)
        return cols, vals

    def design(self, e, n, columns=None):
        """Sparse rows of the basis at points (m, local frame), 16 entries each."""
        cols, vals = self.basis(e, n)
        width = int(self.keep.max()) + 1 if columns is None else columns
        # built in CSR directly: a COO conversion of a million rows costs more than the fit
        indptr = np.arange(0, cols.size + 1, 16, dtype=np.int64)
        return sp.csr_array((vals.ravel(), cols.ravel(), indptr), shape=(e.size, width))

    def centres(self):
        """Centre (m) of each kept coefficient's basis function, in column order, (k, 2)."""
        ii, jj = np.divmod(np.flatnonzero(self.keep >= 0), self.shape[1])
        return np.column_stack([self.te[ii + 2], self.tn[jj + 2]])

    def penalty(self, sd):
        """Thin-plate second-difference rows over the kept coefficients, scaled by 1/sd."""
        ne, nn = self.shape
        idx = self.keep.reshape(ne, nn)
        root2 = np.sqrt(2.0)
        stencils = (
            (((0, 0), (1, 0), (2, 0)), (1.0, -2.0, 1.0)),  # d²/de²
            (((0, 0), (0, 1), (0, 2)), (1.0, -2.0, 1.0)),  # d²/dn²
            (((0, 0), (1, 0), (0, 1), (1, 1)), (root2, -root2, -root2, root2)),  # d²/de dn
        )
        cols, vals = [], []
        for offsets, weights in stencils:
            di = max(o[0] for o in offsets)
            dj = max(o[1] for o in offsets)
            ii, jj = np.meshgrid(np.arange(ne - di), np.arange(nn - dj), indexing="ij")
            c = np.stack([idx[ii.ravel() + a, jj.ravel() + b] for a, b in offsets], axis=1)
            c = c[(c >= 0).all(axis=1)]
            cols.append(c)
            vals.append(np.broadcast_to(np.array(weights) / sd, c.shape))
        width = int(self.keep.max()) + 1
        blocks = [
            sp.csr_array(
                (v.ravel(), (np.repeat(np.arange(c.shape[0]), c.shape[1]), c.ravel())),
                shape=(c.shape[0], width),
            )
            for c, v in zip(cols, vals, strict=True)
        ]
        return sp.vstack(blocks, format="csr")


@njit(cache=True)
def _cubic_weights(x, knots):
    """First basis index and the 4 uniform cubic B-spline weights at x (clipped to the span)."""
    h = knots[1] - knots[0]
    x = min(max(x, knots[3]), knots[knots.size - 4])
    i = min(max(int(np.floor((x - knots[0]) / h)), 3), knots.size - 5)
    t = (x - knots[i]) / h
    w = np.empty(4)
    w[0] = (1 - t) ** 3 / 6
    w[1] = (3 * t**3 - 6 * t**2 + 4) / 6
    w[2] = (-3 * t**3 + 3 * t**2 + 3 * t + 1) / 6
    w[3] = t**3 / 6
    return i - 3, w


@njit(cache=True)
def _evaluate(e, n, te, tn, keep, width, coef):
    """Σ B_i(e) B_j(n) c_ij at points: the design rows' product without storing them."""
    out = np.empty(e.size)
    for m in range(e.size):
        i0, we = _cubic_weights(e[m], te)
        j0, wn = _cubic_weights(n[m], tn)
        total = 0.0
        for a in range(4):
            for b in range(4):
                col = keep[(i0 + a) * width + j0 + b]
                if col >= 0:
                    total += we[a] * wn[b] * coef[col]
        out[m] = total
    return out


def _wander_rows(bins, sigma, tau, dt):
    """Ornstein-Uhlenbeck prior rows over the occupied time bins, scaled to unit variance."""
    k = bins.size
    phi = np.exp(-np.diff(bins) * dt / tau)
    sd = sigma * np.sqrt(1 - phi**2)
    r = np.r_[0, np.repeat(np.arange(1, k), 2)]
    c = np.r_[0, np.column_stack([np.arange(1, k), np.arange(k - 1)]).ravel()]
    v = np.r_[1 / sigma, np.column_stack([1 / sd, -phi / sd]).ravel()]
    return sp.csr_array((v, (r, c)), shape=(k, k))


@dataclass(eq=False)
class TerrainFit:
    """A fitted terrain model (local frame: coordinates minus ``origin``)."""

    grid: _Grid
    n_surface: int
    coef: np.ndarray
    factor: object
    sigma: float  # per-fix scale the covariance is in units of
    bins: np.ndarray | None
    wander_values: np.ndarray | None
    t0: float
    dt: float
    origin: np.ndarray = field(default=None)
    spacing: float = 0.0

    @property
    def factorisations(self):
        """How many normal matrices the fit that made this one factorised."""
        return self.grid.factorisations

    def surface(self, e, n):
        """The surface's height at points (m, local frame), without building their rows."""
        g = self.grid
        e, n = (np.ascontiguousarray(v, dtype=float) for v in (e, n))
        return _evaluate(e, n, g.te, g.tn, g.keep, g.shape[1], self.coef[: self.n_surface])

    def wander_at(self, t):
        if self.bins is None or t is None:
            return np.zeros(np.size(t) if t is not None else 0)
        b = np.floor((t - self.t0) / self.dt).astype(np.int64)
        pos = np.clip(np.searchsorted(self.bins, b), 0, self.bins.size - 1)
        return np.where(np.isfinite(t), self.wander_values[pos], 0.0)

    def design(self, e, n):
        """Sparse rows giving the surface's height at points (m, local frame)."""
        return self.grid.design(e, n, self.n_surface)

    def posterior_sd(self, rows):
        """Standard deviations (in the data's unit) of the functionals ``rows @ coef``.

        The rows of the system were scaled to unit variance, so the inverse normal matrix is
        the posterior covariance of the coefficients; each variance gᵀN⁻¹g is one sparse
        forward substitution (:meth:`SymmetricFactor.quadratic`).
        """
        pad = sp.hstack([rows, sp.csr_array((rows.shape[0], self.coef.size - self.n_surface))])
        return np.sqrt(np.maximum(self.factor.quadratic(pad.tocsr()), 0.0))


def _solve(grid, blocks, sigma, curvature, spacing, wander, dt, weights, previous=None, order=None):
    """One penalised, weighted least-squares fit of the surface (and the wander).

    With ``previous`` (a fit with a factor, over the same unknowns) the system is solved by
    conjugate gradients preconditioned with that factor, from its coefficients, to
    :data:`_CG_RTOL` (a reweighted fit takes a few iterations, far less than a new
    factorisation); the result has no factor then. Otherwise the normal matrix is
    factorised (:class:`SymmetricFactor`, in ``order`` when given and of the right size).
    """
    n_surface = int(grid.keep.max()) + 1
    scale = weights / (sigma / np.sqrt(blocks["count"].to_numpy()))
    design = grid.design(blocks["e"].to_numpy(), blocks["n"].to_numpy(), n_surface)
    parts = [sp.diags_array(scale) @ design]
    prior = [grid.penalty(curvature * spacing**2)]
    coordinates = [grid.centres()]
    bins = wander_values = None
    t0 = 0.0
    if wander is not None:
        t = blocks["t"].to_numpy()
        t0 = float(t.min())
        b = np.floor((t - t0) / dt).astype(np.int64)
        bins, which = np.unique(b, return_inverse=True)
        w_design = sp.csr_array((scale, (np.arange(t.size), which)), shape=(t.size, bins.size))
        parts = [sp.hstack([parts[0], w_design], format="csr")]
        prior = [
            sp.hstack([prior[0], sp.csr_array((prior[0].shape[0], bins.size))]),
            sp.hstack([sp.csr_array((bins.size, n_surface)), _wander_rows(bins, *wander, dt)]),
        ]
        # a bin sits where its fixes are: its couplings are local there
        count = np.bincount(which, minlength=bins.size)
        coordinates.append(
            np.column_stack(
                [np.bincount(which, blocks[k].to_numpy(), bins.size) / count for k in "en"]
            )
        )
    a = sp.vstack(parts + prior, format="csr")
    rhs = np.r_[scale * blocks["u"].to_numpy(), np.zeros(a.shape[0] - len(blocks))]
    normal = (a.T @ a).tocsr()
    # a whisper of ridge: coefficients the data and the prior leave free (none, normally)
    ridge = 1e-9 * normal.diagonal()[normal.diagonal() > 0].min()
    normal = normal + sp.diags_array(np.full(normal.shape[0], ridge))
    aty = a.T @ rhs
    coef = factor = None
    same = previous is not None and previous.coef.size == normal.shape[0]
    if same and (bins is None or np.array_equal(bins, previous.bins)):
        pre = LinearOperator(normal.shape, matvec=previous.factor.solve, dtype=float)
        coef, info = cg(normal, aty, x0=previous.coef, rtol=_CG_RTOL, maxiter=_CG_MAXITER, M=pre)
        coef = coef if info == 0 else None
    if coef is None:
        order = order if order is not None and order.size == normal.shape[0] else None
        factor = SymmetricFactor(normal, np.vstack(coordinates), order)
        grid.factorisations += 1
        coef = factor.solve(aty)
    if bins is not None:
        wander_values = coef[n_surface:]
    return TerrainFit(grid, n_surface, coef, factor, sigma, bins, wander_values, t0, dt)


def _blocks(e, n, u, t, segment, use, statistic):
    """Fixes reduced to blocks along the track: position and time means, ``statistic`` heights."""
    idx = np.flatnonzero(use)
    ee, nn = e[idx], n[idx]
    step = np.r_[0.0, np.hypot(np.diff(ee), np.diff(nn))]
    typical = np.median(step[1:]) if idx.size > 1 else 0.0
    new = np.r_[True, segment[idx][1:] != segment[idx][:-1]]
    new |= step > min(3 * typical, BLOCK_LENGTH)  # a jump or gap in the track
    if t is not None:
        dtime = np.r_[0.0, np.diff(t[idx])]
        new |= np.abs(dtime) > 10 * max(np.median(np.abs(dtime[1:])), 1e-9)
    s = np.cumsum(step)
    run = np.cumsum(new)
    start = s[np.flatnonzero(new)][run - 1]
    piece = np.floor((s - start) / BLOCK_LENGTH).astype(np.int64)
    new[1:] |= piece[1:] != piece[:-1]
    key = np.cumsum(new)
    frame = pd.DataFrame({"e": ee, "n": nn, "u": u[idx], "key": key})
    if t is not None:
        frame["t"] = t[idx]
    groups = frame.groupby("key", sort=True)
    out = groups.mean()
    out["u"] = groups["u"].median() if statistic == "median" else out["u"]
    out["count"] = groups.size()
    return out.reset_index(drop=True)


def white_noise(u, segment):
    """Robust white noise per fix (m): MAD of second differences within segments / √6."""
    d2 = u[2:] - 2 * u[1:-1] + u[:-2]
    same = (segment[2:] == segment[1:-1]) & (segment[1:-1] == segment[:-2])
    d2 = d2[same & np.isfinite(d2)]
    if d2.size < 10:
        return np.nan
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6))


def _robust_scale(r):
    r = r[np.isfinite(r)]
    return float(1.4826 * np.median(np.abs(r - np.median(r)))) if r.size else np.nan


def check_wander(wander):
    if wander is None:
        return None
    try:
        sigma, tau = (float(v) for v in wander)
    except (TypeError, ValueError):
        raise SurveyError(
            f"wander must be a pair (sigma m, correlation time s) or None, got {wander!r}",
            fix="pass e.g. wander=(0.03, 30.0), or None to model no wander",
        ) from None
    check_number("wander sigma", sigma, low=0, low_open=True)
    check_number("wander correlation time", tau, low=0, low_open=True)
    return sigma, tau


def _grid_near_data(e, n, reach, spacing):
    """The spline grid over the data's box, keeping the coefficients near the data only."""
    grid = _Grid(
        _knots(e.min() - reach, e.max() + reach, spacing),
        _knots(n.min() - reach, n.max() + reach, spacing),
    )
    # keep the coefficients the data touch, and a ring wide enough for every wheel
    touched = np.zeros(grid.shape, bool)
    ie = np.clip(np.searchsorted(grid.te, e) - 4, 0, grid.shape[0] - 1)
    jn = np.clip(np.searchsorted(grid.tn, n) - 4, 0, grid.shape[1] - 1)
    touched[ie, jn] = True
    ring = int(np.ceil(reach / spacing)) + 4
    touched = binary_dilation(touched, np.ones((3, 3), bool), iterations=ring)
    grid.keep = np.where(touched.ravel(), np.cumsum(touched.ravel()) - 1, -1)
    return grid


def _huber_fit(grid, blocks, residual, spacing, wander, dt, previous, last):
    """Two Huber-weighted fits of the blocks; returns the fit and the per-fix residual scale.

    Both are solved iteratively, preconditioned by ``previous``'s factor, except the
    ``last`` fit of the model, whose factor the posterior covariance needs.
    """
    weights = 1.0
    for k in range(2):
        start = None if last and k == 1 else previous
        order = None
        if start is None:
            # the same unknowns: the first fit's order serves; its memory goes first
            order, previous.factor = previous.factor.order, None
        fit = _solve(grid, blocks, residual, CURVATURE, spacing, wander, dt, weights, start, order)
        pred = fit.surface(blocks["e"].to_numpy(), blocks["n"].to_numpy())
        if wander is not None:
            pred = pred + fit.wander_at(blocks["t"].to_numpy())
        standard = (blocks["u"].to_numpy() - pred) * np.sqrt(blocks["count"].to_numpy())
        # the per-fix scale about the model: noise, plus whatever the model misses
        residual = max(_robust_scale(standard), _FLOOR)
        weights = np.sqrt(np.minimum(1.0, _HUBER * residual / np.maximum(np.abs(standard), 1e-12)))
    return fit, residual


def fit_terrain(e, n, u, t, seg, use, *, reach, spacing, wander):
    """Fit the ground surface (and the wander, given ``wander`` and ``t``) to the heights.

    Parameters
    ----------
    e, n, u : numpy.ndarray
        Positions and heights of the fixes (m), local frame, shape (n,).
    t : numpy.ndarray or None
        Time of each fix (s).
    seg : numpy.ndarray of int
        Segment code per fix: blocks and second differences do not cross a change.
    use : numpy.ndarray of bool
        The fixes to fit (finite position, height and time).
    reach : float
        How far beyond the data (m) the surface must reach (the wheels).
    spacing : float
        Knot spacing (m).
    wander : (float, float) or None
        Wander prior (m, s); None: not modelled.

    Returns
    -------
    fit : TerrainFit
        Its ``spacing`` is the knot spacing used (``spacing``, or coarser when the
        surveyed area needs more than :data:`MAX_COEFFICIENTS`).
    rejected : numpy.ndarray of bool
        The fixes rejected as outliers.
    noise : float
        White noise per fix (m) from second differences along the track (NaN if too few).
    """
    while True:
        grid = _grid_near_data(e[use], n[use], reach, spacing)
        if int(grid.keep.max()) + 1 <= MAX_COEFFICIENTS:
            break
        # a large survey: coarser knots keep the sparse factorisation in memory and seconds
        spacing *= 1.25

    noise = white_noise(np.where(use, u, np.nan), seg)
    dt = float(np.clip(wander[1] / 10, 0.5, 10.0)) if wander is not None else 1.0
    tt = t if wander is not None else None
    blocks = _blocks(e, n, u, tt, seg, use, "median")
    sigma = max(noise, _FLOOR) if np.isfinite(noise) else 0.01
    # medians of a few fixes scatter about √(π/2) more than means
    fit = first = _solve(grid, blocks, sigma * 1.25, CURVATURE, spacing, wander, dt, 1.0)
    residual = sigma
    # two factorisations in all: the first fit's preconditions the refits, the last's
    # gives the covariance (test_terrain_model.py counts them)
    for rnd in range(2):
        # reject against the latest fit, from scratch: a burst of outliers that bent the
        # first (median) fit must not cost its good neighbours once the fit is straight
        resid = u - fit.surface(e, n) - (fit.wander_at(t) if wander is not None else 0.0)
        scale = max(_robust_scale(resid[use]), _FLOOR)
        rejected = use & (np.abs(resid - np.nanmedian(resid[use])) > REJECT_SIGMAS * scale)
        blocks = _blocks(e, n, u, tt, seg, use & ~rejected, "mean")
        fit, residual = _huber_fit(
            grid, blocks, max(scale, residual), spacing, wander, dt, first, rnd == 1
        )
    fit.sigma = residual
    fit.origin = np.zeros(2)
    fit.spacing = spacing
    return fit, rejected, noise
