"""Receiver latency from the fitted dipoles: the residual lag their misfit holds.

The herringbone estimate (:mod:`processing.positioning._lag_estimate`) lines up anomaly
*peaks*, assuming a peak lies abreast of its target or drifts linearly across track. An
inclined EMI target or a magnetic dipole breaks that: its peak moves along track with the
distance across track in a curve, and one target alone then reads as a lag of ±0.03 s
(sd over random targets, exact positions). The fitted dipoles model the whole anomaly,
not its peak: with the positions re-timed by a small extra lag ``δ`` the model at a
reading moves by its gradient along the travel, ``∇f · v δ``. A lag is the one shift
that goes with the direction of travel, which a target's own position, depth and shape
cannot take up where passes in both directions cross it; solving for ``δ`` with every
fit's parameters free (Gauss-Newton, the parameters projected out per group of fits) is
the maximum-likelihood lag given those fits. Lengths in m, time in s; the sign of the lag:
``docs/conventions.md`` ("Time").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.sparse import csgraph, csr_matrix
from scipy.spatial import cKDTree

from ._lag_result import LAG_CONFIDENCE, LagEstimate
from ._latency import GAP_FACTOR, track_breaks

__all__ = ["FittedChannel", "estimate_lag_from_fits"]

#: Singular values below this fraction of the largest are dropped when a group's
#: parameters are projected out (an unconstrained azimuth of a vertical target).
_RCOND = 1e-9
#: A group keeping less than this fraction of its lag signature once its parameters are
#: projected out holds no lag (crossed in one direction only, where the target's own
#: position takes up any shift). Left out.
_MIN_INFORMATION = 1e-6
#: Step (s or m) of the lag grid of :attr:`LagEstimate.misfit`, and its half-width.
_CURVE_STEP = 0.01
_CURVE_HALF = 0.1


@dataclass(frozen=True, eq=False)
class FittedChannel:
    """One channel's readings and the dipoles fitted to them.

    Attributes
    ----------
    name : str
        Channel name.
    data : numpy.ndarray
        Readings with every background and level the fits do not model taken off (one
        per survey row; data units, NaN where unusable).
    sd : numpy.ndarray
        Each reading's error (data units; NaN where unusable).
    height : float
        Sensor height above the ground (m).
    fits : sequence of processing.dipoles.DipoleFit
        The dipoles fitted to ``data``.
    radius : float
        Fit window radius (m): readings this close to a fit enter the estimate.
    easting, northing : numpy.ndarray
        Where each reading was taken (m), as the fits saw it.
    position_error : float
        Horizontal position error (m per axis) of the readings: each datum's error is
        raised by it times the model's gradient there (effective variance), so a steep
        flank weighs no more than its position allows.
    """

    name: str
    data: np.ndarray
    sd: np.ndarray
    height: float
    fits: tuple
    radius: float
    easting: np.ndarray
    northing: np.ndarray
    position_error: float = 0.0


def _velocity(key, east, north, segment, gap_factor):
    """Each row's velocity and pass.

    The velocity is d(position)/d(key) (m/s, or a unit tangent for a distance key), NaN
    at gaps; a pass is a run between breaks (-1 where there is none).
    """
    n = key.size
    velocity, passes = np.full((n, 2), np.nan), np.full(n, -1)
    idx = np.flatnonzero(np.isfinite(key) & np.isfinite(east) & np.isfinite(north))
    if idx.size < 3:
        return velocity, passes
    idx = idx[np.argsort(key[idx], kind="stable")]
    brk = track_breaks(key[idx], None if segment is None else segment[idx], gap_factor)
    label = np.concatenate([[0], np.cumsum(brk)])
    passes[idx] = label
    for part in np.split(np.arange(idx.size), np.flatnonzero(np.diff(label)) + 1):
        rows = idx[part]
        k = key[rows]
        if rows.size < 3 or not np.all(np.diff(k) > 0):
            continue
        velocity[rows, 0] = np.gradient(east[rows], k)
        velocity[rows, 1] = np.gradient(north[rows], k)
    return velocity, passes


def _groups(positions, reach):
    """Fits whose windows overlap, as index arrays (connected components within ``reach``)."""
    if len(positions) == 0:
        return []
    pairs = cKDTree(positions).query_pairs(reach, output_type="ndarray")
    n = len(positions)
    graph = csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = csgraph.connected_components(graph, directed=False)
    return [np.flatnonzero(label == j) for j in range(label.max() + 1)]


@dataclass(frozen=True, eq=False)
class _Group:
    """One group's lag terms: ``num = gᵀPr``, ``den = gᵀPg``, and each datum's pass."""

    num: float
    den: float
    raw: float
    dof: int
    r: np.ndarray
    g: np.ndarray
    passes: np.ndarray


def _project(design, r, g):
    """Project the columns of ``design`` out of ``r`` and ``g``; also the rank removed."""
    u, s, _ = np.linalg.svd(design, full_matrices=False)
    basis = u[:, s > _RCOND * s[0]]
    return r - basis @ (basis.T @ r), g - basis @ (basis.T @ g), basis.shape[1]


def _group_terms(channel, members, rows, velocity, passes):
    """One group's weighted, projected residual and lag signature (:class:`_Group`)."""
    e, n = channel.easting[rows], channel.northing[rows]
    model = np.zeros(rows.size)
    columns, gradient = [np.ones((rows.size, 1))], np.zeros((rows.size, 2))
    for fit in members:
        value, jac = fit.jacobian(e, n, channel.height)
        model += value
        columns.append(jac)
        # the model at the sensor moves opposite to a move of the target
        gradient -= jac[:, :2]
    signature = np.sum(gradient * velocity[rows], axis=1)
    # effective variance: a steep flank weighs no more than its position error allows
    slope2 = np.sum(gradient**2, axis=1)
    w = 1.0 / np.sqrt(channel.sd[rows] ** 2 + slope2 * channel.position_error**2)
    design = np.hstack(columns) * w[:, None]
    r, g = (channel.data[rows] - model) * w, signature * w
    pr, pg, rank = _project(design, r, g)
    return _Group(float(pg @ pr), float(pg @ pg), float(g @ g), r.size - rank, pr, pg, passes[rows])


def _channel_terms(channel, velocity, passes):
    """The :class:`_Group` terms of the channel's fits."""
    fits = list(channel.fits)
    if not fits:
        return []
    positions = np.array(
        [[f.parameters["target_easting"], f.parameters["target_northing"]] for f in fits]
    )
    usable = (
        np.isfinite(channel.data)
        & np.isfinite(channel.sd)
        & (channel.sd > 0)
        & np.all(np.isfinite(velocity), axis=1)
    )
    candidates = np.flatnonzero(usable)
    if candidates.size == 0:
        return []
    tree = cKDTree(np.column_stack([channel.easting[candidates], channel.northing[candidates]]))
    terms = []
    for members in _groups(positions, 2.0 * channel.radius):
        near = tree.query_ball_point(positions[members], channel.radius)
        rows = candidates[np.unique(np.concatenate([np.asarray(i, int) for i in near]))]
        if rows.size > sum(len(fits[m].parameter_names) for m in members) + 3:
            group = _group_terms(channel, [fits[m] for m in members], rows, velocity, passes)
            terms.append(group)
    return terms


def _half_width(terms, lag, level):
    """Half-width of the interval: least squares, or robust to misfit along each crossing.

    A model error is not white noise: where a fit misses a target's shape, its residual
    runs along the whole crossing of each pass. So besides the least-squares interval
    the variance of ``Σ gᵀPr`` is also taken cluster-robust (the sandwich estimator),
    each pass's crossing of each group one cluster, and the wider interval kept.
    """
    den = sum(t.den for t in terms)
    rss = float(sum(np.sum((t.r - lag * t.g) ** 2) for t in terms))
    dof = sum(t.dof for t in terms) - 1
    half = float(stats.t.ppf(level, dof) * np.sqrt(rss / dof / den)) if dof > 0 else np.nan
    scores = []
    for t in terms:
        contribution = t.g * (t.r - lag * t.g)
        labels, where = np.unique(t.passes, return_inverse=True)
        scores.append(np.bincount(where, weights=contribution, minlength=labels.size))
    scores = np.concatenate(scores)
    clusters = scores.size
    if clusters >= 2:
        variance = clusters / (clusters - 1) * float(np.sum(scores**2)) / den**2
        half = float(np.fmax(half, stats.t.ppf(level, clusters - 1) * np.sqrt(variance)))
    return half


def estimate_lag_from_fits(key, channels, *, unit="s", segment=None, gap_factor=GAP_FACTOR):
    """The residual lag the fitted dipoles' misfit holds, with its interval.

    The positions the fits used are taken to be re-timed already by some lag; the
    estimate is the extra lag ``δ`` (``unit``) that best explains the fits' residuals,
    every fit's parameters (and a level per group) free: per group of fits whose windows
    overlap, the residual ``r`` and the lag's signature ``g = ∇f · v`` (the model's
    change along the travel, ``v`` the track's velocity) are weighted by the readings'
    errors and projected off the group's parameter Jacobian (``P``); then
    ``δ = Σ gᵀPr / Σ gᵀPg``. Groups crossed in one direction only carry no lag and drop
    out. The interval (95 %, Student's t) is the wider of the least-squares one and a
    cluster-robust one, each pass's crossing of each group a cluster: where the fits
    miss a target's shape (a missed or mis-split target) the misfit runs along whole
    crossings, and would otherwise read as a sure lag.

    Parameters
    ----------
    key : array_like
        Time stamp (s) of each row, or its distance along track (m) for ``unit="m"``.
    channels : sequence of FittedChannel
        Each channel's readings and fits (all on the same rows as ``key``).
    unit : {"s", "m"}
        Unit of the lag.
    segment : array_like, optional
        Line or segment label per row: the track's velocity is not taken across a change.
    gap_factor : float
        A step in ``key`` this many times the median step is a gap.

    Returns
    -------
    LagEstimate
        Method ``"dipole fits"``; ``n_anomalies`` counts the groups of fits used, and
        ``lags``/``misfit`` the RMS weighted misfit of the linearised model over
        ``δ ± 0.1``. NaN and a ``reason`` when no group was crossed both ways.
    """
    key = np.asarray(key, dtype=float)
    names = ",".join(c.name for c in channels) or None
    empty = np.array([])

    def refuse(reason):
        return LagEstimate(
            np.nan, (np.nan, np.nan), "dipole fits", 0, 0, names, reason, empty, empty, unit=unit
        )

    seg = None if segment is None else np.asarray(segment)
    terms = []
    for channel in channels:
        velocity, passes = _velocity(key, channel.easting, channel.northing, seg, gap_factor)
        terms += _channel_terms(channel, velocity, passes)
    if not terms:
        return refuse("no fitted dipole has enough readings around it")
    terms = [t for t in terms if t.den > _MIN_INFORMATION * t.raw]
    if not terms:
        return refuse("no fitted dipole was crossed by passes in both directions")
    lag = float(sum(t.num for t in terms) / sum(t.den for t in terms))
    half = _half_width(terms, lag, 0.5 + LAG_CONFIDENCE / 2)
    if not np.isfinite(half):
        return refuse("too few readings around the fits for an interval")
    m = len(terms)
    curve = lag + np.arange(-_CURVE_HALF, _CURVE_HALF + _CURVE_STEP / 2, _CURVE_STEP)
    n_data = sum(t.r.size for t in terms)
    misfit = np.array(
        [np.sqrt(sum(np.sum((t.r - c * t.g) ** 2) for t in terms) / n_data) for c in curve]
    )
    return LagEstimate(
        lag,
        (lag - half, lag + half),
        "dipole fits",
        0,
        m,
        names,
        None,
        curve,
        misfit,
        unit=unit,
    )
