"""Dipole positions by grid search with the linear parameters solved exactly: fit starts.

A grid over positions alone (three unknowns per dipole), with the linear part solved
exactly at each trial (:mod:`processing.dipoles._linear`), finds the global basin
cheaply; the local fits then start there. Searching the axis angles directly does
not, because where ``m2 ≈ m1`` the cost is flat in the angles and a local solver
stalls on a sphere-like or plate-like false minimum.

:func:`joint_positions` does the same for several dipoles at once (close pairs):
positions on grids, every dipole's linear part solved jointly at each trial.

Conventions (axes, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import jit, prange
from scipy.optimize import least_squares

from ._linear import (
    axisymmetric,
    cholesky_solve,
    linear_design,
    linear_fit,
    noise_weights,
    tensor_matrix,
)

__all__ = ["SEARCH_DEPTHS", "candidates", "joint_positions"]


#: Trial depths (m) of the grid search: steps of about 30 % (the local refinement
#: that follows settles the depth).
SEARCH_DEPTHS = tuple(float(d) for d in np.geomspace(0.05, 3.0, 16))


#: Distinct best cells of :func:`joint_positions`' pair grid that are refined.
PAIR_STARTS = 6


def _trial_depths(depth_bounds):
    """The :data:`SEARCH_DEPTHS` within ``depth_bounds`` (m), else their midpoint."""
    low, high = depth_bounds
    depths = np.array([d for d in SEARCH_DEPTHS if low <= d <= high])
    return depths if depths.size else np.array([0.5 * (low + high)])


def _positions_problem(kind, easting, northing, upward, data, weights, direction, depth_bounds):
    """The positions-only least-squares problem of any number of dipoles (variable projection).

    Returns ``(targets_of, linear, residual)``: ``u`` holds (easting, northing, log
    depth) per dipole, depths clipped to ``depth_bounds``; ``linear(targets)`` gives
    the design and the jointly solved linear parts; ``residual(u)`` the weighted misfit.
    """
    w = np.ones(data.size) if weights is None else np.asarray(weights, float)
    wd = w * data
    log_low, log_high = math.log(depth_bounds[0]), math.log(depth_bounds[1])

    def targets_of(u):
        u = np.reshape(u, (-1, 3))
        depths = [math.exp(min(max(z, log_low), log_high)) for z in u[:, 2]]
        return np.column_stack([u[:, 0], u[:, 1], depths])

    def linear(targets):
        design = np.hstack(
            [linear_design(kind, easting, northing, upward, t[None], direction)[0] for t in targets]
        )
        return design, np.linalg.lstsq(design * w[:, None], wd, rcond=None)[0]

    def residual(u):
        design, coef = linear(targets_of(u))
        return (design @ coef - data) * w

    return targets_of, linear, residual


def _lm_from_centre(residual, u0, easting, northing, **options):
    """Levenberg-Marquardt over (easting, northing, log depth) per dipole, as offsets.

    MINPACK's step tolerance is relative to the size of u (``delta <= xtol · |D u|``):
    on UTM positions (4e6 m) it stops the search centimetres from the minimum. The
    offsets from whole metres near the data's centre make it mean what it does near 0.
    """
    centre = [float(np.round(0.5 * (np.min(c) + np.max(c)))) for c in (easting, northing)]
    origin = np.tile([centre[0], centre[1], 0.0], np.size(u0) // 3)
    result = least_squares(lambda d: residual(d + origin), u0 - origin, method="lm", **options)
    result.x = result.x + origin
    return result


def candidates(
    kind,
    easting,
    northing,
    upward,
    data,
    centre,
    *,
    direction=None,
    noise=None,
    radius=0.5,
    step=0.125,
    depth_bounds=(0.01, 10.0),
    keep=2,
):
    """Dipole starts from a position grid search around ``centre``, then a local refinement.

    Parameters
    ----------
    kind : {"emi", "mag"}
    easting, northing, upward, data : ndarray
        Sensor positions (m) and readings (mV or nT) of the window, shape (n,).
    centre : (float, float)
        Centre of the horizontal search (m), e.g. a pick.
    direction : ndarray, optional
        Main-field unit vector; required for ``kind="mag"``.
    noise : float or ndarray, optional
        Standard deviation of each datum (mV or nT), or one for all; residuals are
        divided by it, as in :func:`processing.dipoles.fit_emi`.
    radius, step : float
        Half-width and step (m) of the horizontal search grid.
    depth_bounds : (float, float)
        Depth range (m) searched.
    keep : int
        Number of distinct best positions refined and returned.

    Returns
    -------
    list of ndarray
        Parameter vectors, best position first. EMI: ``(easting, northing, depth,
        m1, m2, axis_inclination, axis_azimuth)`` (angles in degrees, the axis as
        :func:`axisymmetric` gives it), the axial and the plate-like reading of each
        position; magnetics: ``(easting, northing,
        depth, moment_e, moment_n, moment_u)``.

    Examples
    --------
    >>> from processing.dipoles import emi_response
    >>> e, n = np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 41))
    >>> e, n = e.ravel(), n.ravel(); up = np.full(e.size, 0.4)
    >>> d = emi_response(e, n, up, target_easting=0.2, target_northing=-0.1, depth=0.7,
    ...                  m1=4.0, m2=40.0, axis_inclination=-30.0, axis_azimuth=70.0)
    >>> best = candidates("emi", e, n, up, d, (0.0, 0.0))[0]
    >>> np.round(best[:5], 3).tolist()
    [0.2, -0.1, 0.7, 4.0, 40.0]
    """
    weights = noise_weights(noise, np.size(data))
    offsets = np.arange(-radius, radius + 0.5 * step, step)
    depths = _trial_depths(depth_bounds)
    ge, gn, gd = np.meshgrid(centre[0] + offsets, centre[1] + offsets, depths, indexing="ij")
    trial = np.column_stack([ge.ravel(), gn.ravel(), gd.ravel()])
    _, rss = linear_fit(
        easting, northing, upward, data, weights, trial, None if kind == "emi" else direction
    )
    order = np.argsort(rss)
    chosen = []
    for i in order:
        if all(np.hypot(*(trial[i, :2] - trial[j, :2])) > 2.5 * step for j in chosen):
            chosen.append(i)
        if len(chosen) == keep:
            break
    targets_of, linear, residual = _positions_problem(
        kind, easting, northing, upward, data, weights, direction, depth_bounds
    )
    out = []
    for i in chosen:
        u0 = np.array([trial[i, 0], trial[i, 1], math.log(trial[i, 2])])
        u = _lm_from_centre(residual, u0, easting, northing, x_scale=[0.1, 0.1, 0.2], max_nfev=20).x
        target = targets_of(u)[0]
        coef = linear(target[None])[1]
        if kind == "mag":
            out.append(np.concatenate([target, coef]))
            continue
        for m1, m2, inclination, azimuth in axisymmetric(tensor_matrix(coef)):
            out.append(np.array([*target, max(m1, 1e-6), max(m2, 1e-6), inclination, azimuth]))
    return out


def _pair_drop_kernel(gram_i, rhs_i, gram_j, rhs_j, pair, out):
    """Drop in the residual sum of squares for every pair of trial positions.

    ``gram_i`` (mi, p, p), ``rhs_i`` (mi, p), likewise for j, ``pair`` (mi, mj, p, p)
    the cross grams; writes ``out`` (mi, mj): rhsᵀ G⁻¹ rhs of the joint 2p × 2p
    normal equations (columns scaled to unit diagonal, :func:`cholesky_solve`), or
    -inf where they are singular.
    """
    mi, mj, p = pair.shape[0], pair.shape[1], pair.shape[2]
    size = 2 * p
    for a in prange(mi):
        g = np.empty((size, size))
        r = np.empty(size)
        x = np.empty((size, 1))
        scale = np.empty(size)
        for b in range(mj):
            for u in range(p):
                r[u] = rhs_i[a, u]
                r[p + u] = rhs_j[b, u]
                for v in range(p):
                    g[u, v] = gram_i[a, u, v]
                    g[p + u, p + v] = gram_j[b, u, v]
                    g[u, p + v] = pair[a, b, u, v]
                    g[p + v, u] = pair[a, b, u, v]
            for u in range(size):
                scale[u] = math.sqrt(g[u, u]) if g[u, u] > 0 else 1.0
            for u in range(size):
                r[u] /= scale[u]
                x[u, 0] = r[u]
                for v in range(size):
                    g[u, v] /= scale[u] * scale[v]
                g[u, u] += 1e-10
            if not cholesky_solve(g, x):
                out[a, b] = -np.inf
                continue
            drop = 0.0  # rᵀ G⁻¹ r
            for u in range(size):
                drop += r[u] * x[u, 0]
            out[a, b] = drop


_pair_drop_jit = jit(nopython=True, parallel=True, error_model="numpy", cache=True)(
    _pair_drop_kernel
)


def joint_positions(
    kind,
    easting,
    northing,
    upward,
    data,
    positions,
    *,
    direction=None,
    noise=None,
    radius=0.5,
    step=0.125,
    depth_bounds=(0.01, 10.0),
    rounds=4,
):
    """Positions of several dipoles together, every linear part solved jointly at each trial.

    Three stages, each keeping the best residual so far:

    1. every pair of dipoles on a coarse grid (twice ``step``, every other depth of
       :data:`SEARCH_DEPTHS`) around where they are, all combinations at once (a
       compiled 2p × 2p solve each, the other dipoles projected out); the
       :data:`PAIR_STARTS` best distinct cells are refined by Levenberg-Marquardt.
       One at a time stalls when both start off: the first moves to fit both.
    2. coordinate descent: each dipole in turn moves to the best position on the
       fine grid (``radius``, ``step``) with the others' linear parts re-solved
       with it. Holding their amplitudes instead lets a strong neighbour's error
       steer a weak one into a false minimum.
    3. Levenberg-Marquardt over all positions (variable projection).

    Parameters
    ----------
    kind : {"emi", "mag"}
    easting, northing, upward, data : ndarray
        Sensor positions (m) and readings (mV or nT), shape (n,).
    positions : array_like
        Shape (k, 3): starting (easting, northing, depth) of each dipole (m).
    direction, noise, radius, step, depth_bounds
        As in :func:`candidates`.
    rounds : int
        Most sweeps over the dipoles (fewer when a sweep moves none).

    Returns
    -------
    (ndarray, ndarray, float)
        Positions (k, 3), linear parts (k, 6) tensor entries in the order of
        :data:`processing.dipoles.TENSOR_ENTRIES` for EMI or (k, 3) moments for
        magnetics, and the residual sum of squares (divided by the noise).

    Examples
    --------
    Two EMI targets 0.6 m apart, started from one pick each 0.3 m off:

    >>> from processing.dipoles import emi_response
    >>> e, n = np.meshgrid(np.linspace(-1.5, 1.5, 7), np.linspace(-1.5, 1.5, 61))
    >>> e, n = e.ravel(), n.ravel(); up = np.full(e.size, 0.4)
    >>> one = dict(m1=4.0, m2=30.0, axis_inclination=-30.0, axis_azimuth=70.0)
    >>> d = (emi_response(e, n, up, target_easting=-0.3, target_northing=0.1, depth=0.5, **one)
    ...      + emi_response(e, n, up, target_easting=0.3, target_northing=0.0, depth=0.8, **one))
    >>> found, _, _ = joint_positions("emi", e, n, up, d, [(-0.5, 0.3, 0.4), (0.1, 0.2, 0.5)])
    >>> np.round(found, 3).tolist()
    [[-0.3, 0.1, 0.5], [0.3, 0.0, 0.8]]
    """
    start = np.atleast_2d(np.asarray(positions, float))
    k = start.shape[0]
    p = 6 if kind == "emi" else 3
    weights = noise_weights(noise, np.size(data))
    w = np.ones(data.size) if weights is None else weights
    wd = w * data
    low, high = depth_bounds

    def design_of(target):
        return linear_design(kind, easting, northing, upward, target, direction)

    all_depths = _trial_depths(depth_bounds)
    current = start.copy()
    current[:, 2] = np.clip(current[:, 2], low, high)

    def trial_positions(centre, spacing, depths):
        """Trial positions around ``centre``, it first: a search never makes the fit worse."""
        e0, n0, z0 = centre
        offsets = np.arange(-radius, radius + 0.5 * spacing, spacing)
        ge, gn, gd = np.meshgrid(e0 + offsets, n0 + offsets, depths, indexing="ij")
        return np.vstack([[e0, n0, z0], np.column_stack([ge.ravel(), gn.ravel(), gd.ravel()])])

    def trial_set(centre, spacing, depths):
        """Trial positions and their weighted designs (m, n, p)."""
        trial = trial_positions(centre, spacing, depths)
        return trial, design_of(trial) * w[None, :, None]

    def held_basis(moving):
        """Orthonormal basis of the held dipoles' weighted design columns (n, q)."""
        rest = [j for j in range(k) if j not in moving]
        if not rest:
            return np.zeros((data.size, 0))
        held = np.hstack([design_of(current[j][None])[0] * w[:, None] for j in rest])
        return np.linalg.qr(held)[0]

    def off(a, basis):
        """Designs (m, n, p) projected off the held columns: their fit is solved jointly."""
        if not basis.shape[1]:
            return a
        m = a.shape[0]
        columns = a.transpose(1, 0, 2).reshape(data.size, -1)
        columns = columns - basis @ (basis.T @ columns)
        return columns.reshape(data.size, m, p).transpose(1, 0, 2)

    targets_of, linear, residual = _positions_problem(
        kind, easting, northing, upward, data, weights, direction, depth_bounds
    )

    def refine(positions):
        """Levenberg-Marquardt over every position (linear parts solved): (positions, rss)."""
        u0 = np.column_stack([positions[:, :2], np.log(positions[:, 2])]).ravel()
        r0 = residual(u0)
        result = _lm_from_centre(
            residual, u0, easting, northing, x_scale=np.tile([0.1, 0.1, 0.2], k), max_nfev=20 * k
        )
        if not float(result.fun @ result.fun) < float(r0 @ r0):  # it wandered: keep the start
            return positions.copy(), float(r0 @ r0)
        return targets_of(result.x), float(result.fun @ result.fun)

    best, best_rss = refine(current)
    current = best.copy()
    if k >= 2:
        # every pair jointly on a coarse grid: one at a time stalls when both start
        # off (the first moves to fit both). The grid is too coarse to rank nearby
        # positions (a 1/r⁶ misfit is steep), so the best few distinct cells are refined.
        coarse = 2 * step
        for i in range(k):
            for j in range(i + 1, k):
                basis = held_basis((i, j))
                rest = wd - basis @ (basis.T @ wd)
                ti, ai = trial_set(current[i], coarse, all_depths[::2])
                tj, aj = trial_set(current[j], coarse, all_depths[::2])
                ai, aj = off(ai, basis), off(aj, basis)
                mi, mj = len(ti), len(tj)
                pair = ai.transpose(0, 2, 1).reshape(mi * p, -1) @ aj.transpose(1, 0, 2).reshape(
                    -1, mj * p
                )
                drop = np.empty((mi, mj))
                _pair_drop_jit(
                    np.matmul(ai.transpose(0, 2, 1), ai),
                    ai.transpose(0, 2, 1) @ rest,
                    np.matmul(aj.transpose(0, 2, 1), aj),
                    aj.transpose(0, 2, 1) @ rest,
                    np.ascontiguousarray(pair.reshape(mi, p, mj, p).transpose(0, 2, 1, 3)),
                    drop,
                )
                chosen = []
                for index in np.argsort(drop.ravel())[::-1][:500]:
                    a, b = divmod(int(index), mj)
                    if not np.isfinite(drop[a, b]):
                        break
                    if all(
                        max(np.hypot(*(ti[a, :2] - ti[c, :2])), np.hypot(*(tj[b, :2] - tj[d, :2])))
                        > 1.5 * coarse
                        or abs(math.log(ti[a, 2] / ti[c, 2])) + abs(math.log(tj[b, 2] / tj[d, 2]))
                        > 0.8
                        for c, d in chosen
                    ):
                        chosen.append((a, b))
                    if len(chosen) == PAIR_STARTS:
                        break
                for a, b in chosen:
                    trial = current.copy()
                    trial[i], trial[j] = ti[a], tj[b]
                    found, rss = refine(trial)
                    if rss < best_rss:
                        best, best_rss = found, rss
                current = best.copy()
    for _ in range(rounds if k > 1 else 1):
        moved = False
        for i in range(k):
            trial = trial_positions(current[i], step, all_depths)
            rest = [j for j in range(k) if j != i]
            held = np.hstack([design_of(current[j][None])[0] for j in rest]) if rest else None
            rss = linear_fit(easting, northing, upward, data, weights, trial, direction, held)[1]
            best_index = int(np.argmin(np.where(np.isfinite(rss), rss, np.inf)))
            if rss[best_index] < rss[0] * (1 - 1e-12):
                moved = True
                current[i] = trial[best_index]
        if not moved:
            break
    found, rss = refine(current)
    if rss > best_rss:
        found, rss = best, best_rss
    coef = linear(found)[1].reshape(k, p)
    return found, coef, rss
