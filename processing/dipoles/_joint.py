"""Joint refinement of several dipoles over all their data, and the joint position starts.

Conventions (axes, angles, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import itertools

import numpy as np

from .._validation import check_option
from ..errors import ValueRangeError
from ._forward import KINDS, PARAMETER_NAMES, kernel_angles
from ._linear import axisymmetric, tensor_matrix
from ._problem import AMPLITUDE_COLUMNS, DipoleProblem, least_squares_from, multistart, polish
from ._results import summarise
from ._search import joint_positions
from ._single import default_bounds, field_setup, fit_data, search_starts

__all__ = ["refine_joint"]


def search_around(problem, full, dipole, lower, upper):
    """``full`` with one dipole replaced by the best grid-search start near it.

    The others are held: the search sees the data minus their model. Keeps
    ``full`` when no candidate lowers the projected cost.
    """
    size = problem.size
    base = dipole * size
    full = problem.with_geometry(np.clip(full, lower, upper)[problem.geometry])[0]
    others = full.copy()
    amplitudes = [base + j for j in AMPLITUDE_COLUMNS[problem.kind]]
    others[amplitudes] = 0.0  # this dipole off: the model of the others
    model, _ = problem.evaluate(others)
    # the data near it: a joint problem may span many anomalies
    near = np.hypot(problem.flat[0] - full[base], problem.flat[1] - full[base + 1]) <= 1.2
    if near.sum() < 3 * size:
        return full
    candidates = search_starts(
        problem.kind,
        tuple(f[near] for f in problem.flat),
        (problem.data - model)[near],
        None if problem.weights is None else problem.weights[near],
        (full[base], full[base + 1]),
        lower[base : base + size],
        upper[base : base + size],
        problem.direction,
    )
    trials = []
    for candidate in candidates:
        trial = full.copy()
        trial[base : base + size] = candidate
        trials.append(np.clip(trial, lower, upper))
    return _cheapest(problem, full, trials)


def _cheapest(problem, full, trials):
    """Whichever of ``full`` and ``trials`` has the least projected cost (``full`` on ties)."""
    best, best_cost = full, problem.projected_cost(problem.to_projected(full))
    for trial in trials:
        cost = problem.projected_cost(problem.to_projected(trial))
        if np.isfinite(cost) and cost < best_cost:
            best, best_cost = trial, cost
    return best


def _joint_start(problem, full, lower, upper):
    """``full`` with every dipole placed by the joint position search, if that is better.

    :func:`processing.dipoles.joint_positions` moves the dipoles over position
    grids with all their linear parts solved jointly; for EMI every combination of
    the dipoles' axial and plate-like tensor readings is then tried (the best by
    projected cost is kept).
    """
    size, count = problem.size, problem.n_dipoles
    full = np.clip(full, lower, upper)
    found, coef, _ = joint_positions(
        problem.kind,
        *problem.flat,
        problem.data,
        full.reshape(count, size)[:, :3],
        direction=problem.direction,
        noise=None if problem.weights is None else 1.0 / problem.weights,
        depth_bounds=(lower[2], upper[2]),
    )
    if problem.kind == "emi":
        readings = [axisymmetric(tensor_matrix(c)) for c in coef]
        # 2^k combinations for small groups, else all axial and all plate-like
        combos = (
            itertools.product((0, 1), repeat=count) if count <= 3 else ((0,) * count, (1,) * count)
        )
        starts = []
        for combo in combos:
            parts = []
            for d, c in enumerate(combo):
                m1, m2, inclination, azimuth = readings[d][c]
                theta, phi = kernel_angles(inclination, azimuth)
                parts.append([*found[d], max(m1, 1e-6), max(m2, 1e-6), theta, phi])
            starts.append(np.concatenate(parts))
    else:
        starts = [np.column_stack([found, coef]).ravel()]
    return _cheapest(problem, full, [np.clip(start, lower, upper) for start in starts])


def refine_joint(
    kind,
    easting,
    northing,
    upward,
    data,
    fits,
    *,
    field_inclination=None,
    field_declination=None,
    bounds=None,
    noise=None,
    max_nfev=100,
    search=False,
):
    """Refine many dipoles jointly over all their data, starting from separate fits.

    Fits of neighbouring anomalies made on separate windows each see the other's
    tail; one joint least-squares fit of every dipole over the union of the data
    removes that bias. Only a local refinement from the given fits (variable
    projection, then a bounded polish of every parameter); the joint covariance's
    blocks give each dipole's uncertainties.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    easting, northing, upward, data : array_like
        As in :func:`fit_emi` (mV) or :func:`fit_mag` (nT).
    fits : sequence of DipoleFit
        Starting dipoles, all of ``kind``.
    field_inclination, field_declination : float, optional
        Required for ``kind="mag"`` (degrees).
    bounds, noise
        As in :func:`fit_emi`.
    max_nfev : int
        Most evaluations of each stage.
    search : bool
        Also start from the joint position search of
        :func:`processing.dipoles.joint_positions` (all dipoles' positions on
        grids, their linear parts solved jointly) and keep the better fit: a close
        pair fitted one at a time often ends with the stronger target's dipole
        between the two and the weaker one off to the side.

    Returns
    -------
    list of DipoleFit
        In the order of ``fits``; each has the joint misfit and coherence.

    Examples
    --------
    >>> from processing.dipoles import emi_response, fit_seeded
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.5), np.arange(-1.5, 1.51, 0.05))
    >>> one = dict(depth=0.5, m1=5.0, m2=30.0, axis_inclination=0.0, axis_azimuth=60.0)
    >>> data = (emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.0, **one)
    ...         + emi_response(e, n, 0.4, target_easting=0.5, target_northing=0.3, **one))
    >>> starts = fit_seeded("emi", e, n, 0.4, data, [(-0.3, 0.1), (0.4, 0.2)], n_starts=0)
    >>> starts = starts.dipoles
    >>> joint = refine_joint("emi", e, n, 0.4, data, starts)
    >>> sorted(round(f.parameters["depth"], 3) for f in joint)
    [0.5, 0.5]
    """
    kind = check_option("kind", kind, KINDS)
    fits = list(fits)
    if not fits or any(f.kind != kind for f in fits):
        raise ValueRangeError(
            f"refine_joint needs at least one {kind} DipoleFit", fix="pass the fits to refine"
        )
    direction, field_angles = field_setup(kind, field_inclination, field_declination)
    names = PARAMETER_NAMES[kind]
    size = len(names)
    flat, data, weights = fit_data(easting, northing, upward, data, noise, size * len(fits))
    lower1, upper1 = default_bounds(kind, flat, bounds)
    count = len(fits)
    lower, upper = np.tile(lower1, count), np.tile(upper1, count)
    start = np.concatenate([[f.parameters[name] for name in names] for f in fits])
    if kind == "emi":  # public degrees -> the kernels' (θ, φ) in radians
        for k, f in enumerate(fits):
            start[k * size + 5 : k * size + 7] = kernel_angles(
                f.parameters["axis_inclination"], f.parameters["axis_azimuth"]
            )
    problem = DipoleProblem(kind, flat, data, weights, direction, count, {})
    if search and count > 1:
        start = np.clip(start, lower, upper)
        found = _joint_start(problem, start, lower, upper)
        result, n_run = multistart(problem, [start, found], lower, upper)
        return summarise(problem, result, n_run, noise is not None, field_angles)[0]
    stage = least_squares_from(
        problem.origin[problem.geometry],
        problem.projected_residual,
        problem.to_projected(start),
        problem.projected_jacobian,
        method="lm",
        x_scale="jac",
        ftol=1e-8,
        xtol=1e-8,
        gtol=1e-8,
        max_nfev=max_nfev,
    )
    initial = problem.from_projected(problem.to_projected(np.clip(start, lower, upper)))
    full = initial
    if np.isfinite(stage.cost):
        # clip the geometry into the bounds, then re-solve the amplitudes for it
        u = stage.x.copy()
        g = problem.expand(problem.from_projected(u)[problem.free])[problem.geometry]
        g = np.clip(g, lower[problem.geometry], upper[problem.geometry])
        candidate = problem.with_geometry(g)[0]
        if problem.projected_cost(problem.to_projected(candidate)) <= problem.projected_cost(
            problem.to_projected(initial)
        ):
            full = candidate
    # then every parameter together, bounded: the projected problem of EMI data is
    # only piecewise smooth (the non-negative amplitudes), the full one is smooth
    polished = polish(problem, full, lower, upper, 1e-10, max_nfev)
    dipoles, _ = summarise(problem, polished, 1, noise is not None, field_angles)
    return dipoles
