"""Fits of several overlapping dipoles: model selection by BIC/AIC, or one per picked seed.

Conventions (axes, angles, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import check_number, check_option
from ..errors import ValueRangeError
from ._forward import KINDS, PARAMETER_NAMES
from ._joint import search_around
from ._problem import DipoleProblem, multistart
from ._results import MultiDipoleFit, summarise
from ._single import (
    default_bounds,
    depth_guess,
    field_setup,
    fit_data,
    new_dipole,
    screen,
    strike_guess,
)

__all__ = [
    "CANCELLING_RATIO",
    "CRITERIA",
    "cancelling",
    "effective_size",
    "fit_multi",
    "fit_seeded",
]


#: Model-selection criteria of :func:`fit_multi`.
CRITERIA = ("bic", "aic")


#: A dipole of :func:`fit_seeded` predicting more than this many times the largest
#: |datum| is one of a cancelling pair; a model holding one is never preferred.
CANCELLING_RATIO = 3.0


def fit_multi(
    kind,
    easting,
    northing,
    upward,
    data,
    *,
    max_dipoles=3,
    criterion="bic",
    min_improvement=0.01,
    n_starts=10,
    seed=0,
    field_inclination=None,
    field_declination=None,
    bounds=None,
    noise=None,
):
    """Fit 1 to ``max_dipoles`` dipoles jointly and choose how many the data support.

    The one-dipole model is :func:`fit_emi` / :func:`fit_mag`. Each larger model
    starts from the previous one plus a new dipole at the peak of the previous
    model's residual (an informed start and ``n_starts`` random ones around it);
    all amplitudes are re-solved linearly for each start and all parameters refined
    jointly.

    **How the number is decided**: counts are tried in order and a dipole is added
    only while it both lowers the criterion (BIC ``n ln(SS_res/n) + k ln n`` or
    AIC ``n ln(SS_res/n) + 2k``, ``k`` free parameters) and lowers the RMS misfit by
    at least ``min_improvement`` times the standard deviation of the data. The
    second test stops noise-free or very clean data from "improving" with dipoles
    that only fit rounding error, where ``ln(SS_res)`` keeps falling.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    easting, northing, upward, data : array_like
        As in :func:`fit_emi` (mV) or :func:`fit_mag` (nT).
    max_dipoles : int
        Largest count tried (1 to 5).
    criterion : str
        One of :data:`CRITERIA`.
    min_improvement : float
        Least misfit reduction per added dipole, as a fraction of the data's
        standard deviation.
    n_starts, seed, bounds, noise
        As in :func:`fit_emi`; ``bounds`` apply to every dipole.
    field_inclination, field_declination : float, optional
        Required for ``kind="mag"`` (degrees).

    Returns
    -------
    MultiDipoleFit

    Examples
    --------
    >>> from processing.dipoles import emi_response
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.25), np.arange(-1.5, 1.51, 0.05))
    >>> one = dict(depth=0.4, m1=10.0, m2=40.0, axis_inclination=0.0, axis_azimuth=90.0)
    >>> data = (emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.0, **one)
    ...         + emi_response(e, n, 0.4, target_easting=0.4, target_northing=0.1, **one))
    >>> result = fit_multi("emi", e, n, 0.4, data, max_dipoles=2, n_starts=2)
    >>> result.n_dipoles
    2
    """
    kind = check_option("kind", kind, KINDS)
    criterion = check_option("criterion", criterion, CRITERIA)
    max_dipoles = int(check_number("max_dipoles", max_dipoles, low=1, high=5))
    min_improvement = check_number("min_improvement", min_improvement, low=0.0)
    n_starts = int(check_number("n_starts", n_starts, low=0, high=10_000))
    direction, field_angles = field_setup(kind, field_inclination, field_declination)
    size = len(PARAMETER_NAMES[kind])
    flat, data, weights = fit_data(easting, northing, upward, data, noise, size)
    rng = np.random.default_rng(seed)
    lower1, upper1 = default_bounds(kind, flat, bounds)
    n = data.size
    spread = float(np.std(data))
    fits, table = {}, []
    previous = None
    for count in range(1, max_dipoles + 1):
        if count * size >= n:
            break
        problem = DipoleProblem(kind, flat, data, weights, direction, count, {})
        lower, upper = np.tile(lower1, count), np.tile(upper1, count)
        if previous is None:
            starts = [new_dipole(kind, flat, data, lower1, upper1, rng, True)]
            starts += [
                new_dipole(kind, flat, data, lower1, upper1, rng, False) for _ in range(n_starts)
            ]
        else:
            model, _ = DipoleProblem(kind, flat, data, weights, direction, count - 1, {}).evaluate(
                previous
            )
            residual = data - model
            starts = [
                np.concatenate(
                    [previous, new_dipole(kind, flat, residual, lower1, upper1, rng, informed)]
                )
                for informed in [True] + [False] * n_starts
            ]
        starts[:1] = screen(problem, starts[0], count - 1, lower, upper)
        result, n_run = multistart(problem, starts, lower, upper)
        dipoles, ss_res = summarise(problem, result, n_run, noise is not None, field_angles)
        previous = problem.expand(result.x)
        k = size * count
        # guard ln(0) for exact fits
        log_term = n * math.log(max(ss_res / n, np.finfo(float).tiny))
        strength = [_strength(kind, d) for d in dipoles]
        order = np.argsort(strength)[::-1]
        fits[count] = [dipoles[i] for i in order]
        table.append(
            {
                "n_dipoles": count,
                "misfit": dipoles[0].misfit,
                "bic": log_term + k * math.log(n),
                "aic": log_term + 2.0 * k,
                "n_parameters": k,
            }
        )
    chosen = 1
    for row, following in zip(table, table[1:], strict=False):
        better = following[criterion] < row[criterion]
        enough = row["misfit"] - following["misfit"] >= min_improvement * spread
        if not (better and enough):
            break
        chosen = following["n_dipoles"]
    return MultiDipoleFit(
        kind=kind,
        n_dipoles=chosen,
        dipoles=fits[chosen],
        table=table,
        criterion=criterion,
        fits=fits,
    )


def cancelling(fits, easting, northing, upward, data):
    """Whether some fit predicts far more than the data hold: one of a cancelling pair.

    Two close magnetic dipoles with large opposite moments fit a residual's
    gradient (position error, a non-dipolar target) better than any single one,
    and each alone is unphysical: it predicts more than :data:`CANCELLING_RATIO`
    times the largest |datum|. EMI dipoles cannot cancel (non-negative
    polarisabilities).

    Parameters
    ----------
    fits : sequence of DipoleFit
    easting, northing, upward, data : ndarray
        The fitted data (m; mV or nT).

    Returns
    -------
    bool
    """
    peak = float(np.max(np.abs(data))) if np.size(data) else 0.0
    return any(
        float(np.max(np.abs(f.predict(easting, northing, upward)))) > CANCELLING_RATIO * peak
        for f in fits
    )


def _seeded_start(kind, flat, data, seeds, lower1, upper1):
    """One dipole per seed (easting, northing): depth and strike from the nearest datum."""
    size = len(PARAMETER_NAMES[kind])
    parts = []
    for e0, n0 in seeds:
        index = int(np.argmin(np.hypot(flat[0] - e0, flat[1] - n0)))
        params = np.zeros(size)
        params[0], params[1] = e0, n0
        params[2] = depth_guess(kind, flat, data, index, lower1[2], upper1[2])
        if kind == "emi":
            params[3:5] = 1.0
            params[5] = 0.5 * math.pi
            params[6] = strike_guess(flat, np.abs(data), index)
        parts.append(np.clip(params, lower1, upper1))
    return np.concatenate(parts) if parts else np.zeros(0)


def fit_seeded(
    kind,
    easting,
    northing,
    upward,
    data,
    seeds,
    *,
    max_extra=1,
    prune=True,
    criterion="bic",
    min_improvement=0.01,
    n_starts=2,
    seed=0,
    field_inclination=None,
    field_declination=None,
    bounds=None,
    noise=None,
):
    """Fit one dipole per seed position jointly, then let the data add or drop dipoles.

    :func:`fit_multi` finds every dipole from residual peaks; when the anomalies
    were already picked (several overlapping ones, or the two lobes of a magnetic
    anomaly), starting each dipole at its pick is faster and lands in the right
    basin far more often. Each seeded dipole is first placed by the position grid
    search of :mod:`processing.dipoles._search` (±0.5 m, linear part solved exactly)
    on the data minus the others' model (two sweeps), then all are refined jointly
    from that start and
    ``n_starts`` perturbed copies. Then, as in :func:`fit_multi`, the weakest
    dipole is dropped while the smaller model is as good by the criterion or the
    misfit barely changes (``prune``; e.g. two seeds on one magnetic anomaly),
    and up to ``max_extra`` dipoles are added at the residual peak while each
    lowers the criterion and the RMS misfit by ``min_improvement`` times the
    data's standard deviation (two targets under one pick). A model holding a
    :func:`cancelling` pair (two dipoles with large opposite moments) is never
    preferred to one without.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    easting, northing, upward, data : array_like
        As in :func:`fit_emi` (mV) or :func:`fit_mag` (nT).
    seeds : array_like
        Shape (k, 2): start positions (easting, northing) in metres, k ≥ 1.
    max_extra : int
        Most dipoles added beyond the seeds.
    prune : bool
        Try dropping seeded dipoles the data do not need.
    criterion, min_improvement, n_starts, seed, bounds, noise
        As in :func:`fit_multi`.
    field_inclination, field_declination : float, optional
        Required for ``kind="mag"`` (degrees).

    Returns
    -------
    MultiDipoleFit
        ``dipoles`` are those of the chosen model, strongest first.

    Examples
    --------
    >>> from processing.dipoles import emi_response
    >>> e, n = np.meshgrid(np.arange(-1.5, 1.51, 0.5), np.arange(-1.5, 1.51, 0.05))
    >>> one = dict(depth=0.5, m1=5.0, m2=30.0, axis_inclination=0.0, axis_azimuth=60.0)
    >>> data = (emi_response(e, n, 0.4, target_easting=-0.4, target_northing=0.0, **one)
    ...         + emi_response(e, n, 0.4, target_easting=0.5, target_northing=0.3, **one))
    >>> result = fit_seeded("emi", e, n, 0.4, data, [(-0.3, 0.1), (0.4, 0.2)], n_starts=1)
    >>> result.n_dipoles, sorted(round(d.parameters["depth"], 3) for d in result.dipoles)
    (2, [0.5, 0.5])
    """
    kind = check_option("kind", kind, KINDS)
    criterion = check_option("criterion", criterion, CRITERIA)
    max_extra = int(check_number("max_extra", max_extra, low=0, high=4))
    min_improvement = check_number("min_improvement", min_improvement, low=0.0)
    n_starts = int(check_number("n_starts", n_starts, low=0, high=10_000))
    seeds = np.asarray(seeds, dtype=np.float64).reshape(-1, 2) if len(seeds) else np.zeros((0, 2))
    if seeds.shape[0] < 1 or not np.all(np.isfinite(seeds)):
        raise ValueRangeError(
            "seeds must be at least one finite (easting, northing) pair",
            fix="pass the picked anomaly positions, shape (k, 2), in metres",
        )
    direction, field_angles = field_setup(kind, field_inclination, field_declination)
    size = len(PARAMETER_NAMES[kind])
    flat, data, weights = fit_data(easting, northing, upward, data, noise, size)
    rng = np.random.default_rng(seed)
    lower1, upper1 = default_bounds(kind, flat, bounds)
    n = data.size
    spread = float(np.std(data))

    def solve(full):
        count = full.size // size
        problem = DipoleProblem(kind, flat, data, weights, direction, count, {})
        lower, upper = np.tile(lower1, count), np.tile(upper1, count)
        full = np.clip(full, lower, upper)
        for _ in range(2 if count > 1 else 1):
            for k in range(count):
                full = search_around(problem, full, k, lower, upper)
        starts = [full]
        for _ in range(n_starts):
            jitter = full.copy()
            for k in range(count):
                jitter[k * size : k * size + 2] += rng.normal(scale=0.1, size=2)
                jitter[k * size + 2] *= rng.uniform(0.75, 1.33)
                if kind == "emi":
                    jitter[k * size + 5 : k * size + 7] = rng.uniform(0.0, math.pi, 2)
            starts.append(jitter)
        result, n_run = multistart(problem, starts, lower, upper)
        dipoles, ss_res = summarise(problem, result, n_run, noise is not None, field_angles)
        if weights is not None:
            ss_res = 2.0 * float(result.cost)  # weighted: per-datum noise (e.g. position error)
        log_term = n * math.log(max(ss_res / n, np.finfo(float).tiny))
        k = size * count
        row = {
            "n_dipoles": count,
            "misfit": dipoles[0].misfit,
            "bic": log_term + k * math.log(n),
            "aic": log_term + 2.0 * k,
            "n_parameters": k,
            "cancelling": cancelling(dipoles, *flat, data),
            "ss_res": ss_res,
            "n_effective": effective_size(result.fun),
        }
        return problem.expand(result.x), dipoles, row

    def better(small, large):
        """Whether the larger model earns its extra dipole.

        The criterion counts the larger model's residual as ``n_effective`` independent
        data: a dipole that only soaks up a misfit correlated along track (a position
        error, a wandering background) leaves it correlated and earns little, one that
        fits a second target leaves noise.
        """
        if large["cancelling"] != small["cancelling"]:
            return small["cancelling"]  # the model without a cancelling pair
        m = large["n_effective"]
        penalty = math.log(m) if criterion == "bic" else 2.0

        def score(row):
            return (
                m * math.log(max(row["ss_res"] / n, np.finfo(float).tiny))
                + row["n_parameters"] * penalty
            )

        return (
            score(large) < score(small)
            and small["misfit"] - large["misfit"] >= min_improvement * spread
        )

    fits, table = {}, []
    full = _seeded_start(kind, flat, data, seeds, lower1, upper1)
    while full.size // size * size >= n:
        full = full[:-size]
    current = solve(full)
    fits[current[2]["n_dipoles"]] = current[1]
    table.append(current[2])
    while prune and current[2]["n_dipoles"] > 1:
        # weakest by its signal over these data: a shallow tiny dipole fitting a
        # wiggle can out-rank a deep real one by polarisability over depth⁶
        weakest = int(np.argmin([_energy(flat, d) for d in current[1]]))
        keep = np.delete(current[0].reshape(-1, size), weakest, axis=0).ravel()
        smaller = solve(keep)
        table.append(smaller[2])
        if better(smaller[2], current[2]):
            break
        current = smaller
        fits[current[2]["n_dipoles"]] = current[1]
    for _ in range(max_extra):
        count = current[2]["n_dipoles"] + 1
        if count * size >= n or count > 5:
            break
        model, _ = DipoleProblem(kind, flat, data, weights, direction, count - 1, {}).evaluate(
            current[0]
        )
        extra = new_dipole(kind, flat, data - model, lower1, upper1, rng, True)
        larger = solve(np.concatenate([current[0], extra]))
        table.append(larger[2])
        if not better(current[2], larger[2]):
            break
        current = larger
        fits[current[2]["n_dipoles"]] = current[1]
    order = np.argsort([_energy(flat, d) for d in current[1]])[::-1]
    return MultiDipoleFit(
        kind=kind,
        n_dipoles=current[2]["n_dipoles"],
        dipoles=[current[1][i] for i in order],
        table=table,
        criterion=criterion,
        fits=fits,
    )


def effective_size(residual):
    """Independent data a residual series is worth, from its lag-one autocorrelation ρ.

    ``n (1 - ρ) / (1 + ρ)`` for an AR(1) series (ρ > 0), at least 2 and at most ``n``;
    the residual in the data's order (readings along track).

    Examples
    --------
    >>> effective_size(np.random.default_rng(0).normal(size=1000)) > 900
    True
    >>> round(effective_size(np.sin(np.linspace(0, 20, 1000))))
    2
    """
    r = np.asarray(residual, float)
    r = r[np.isfinite(r)] - np.mean(r[np.isfinite(r)])
    n = r.size
    denominator = float(r @ r)
    if n < 3 or denominator <= 0:
        return float(max(n, 1))
    rho = float(r[1:] @ r[:-1]) / denominator
    if rho <= 0:
        return float(n)
    return float(min(n, max(2.0, n * (1.0 - rho) / (1.0 + rho))))


def _energy(flat, fit):
    """Sum of squares of one dipole's predicted signal at the sensors ``flat``."""
    value = fit.predict(flat[0], flat[1], flat[2])
    return float(value @ value)


def _strength(kind, fit):
    """Peak-signal proxy for ordering dipoles: polarisability or moment over distance."""
    p = fit.parameters
    if kind == "emi":
        return (p["m1"] + p["m2"]) / p["depth"] ** 6
    return p["amplitude"] / p["depth"] ** 3
