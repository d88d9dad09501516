"""Receiver latency: re-time positions along the track.

A GNSS receiver reports its fix some time after the sensor reads, so the position logged
with a reading is where the antenna was ``lag`` seconds before it. :func:`retime_positions`
gives each reading the track's position at ``t + lag`` (interpolated along the track,
within its segment, never across a gap); :func:`retime_by_distance` does the same in metres
along track for distance-triggered files without time.
:func:`processing.positioning.estimate_lag` finds the lag from the data.

The sign of the lag, and time itself: ``docs/conventions.md`` ("Time").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate

from .._validation import check_number, check_option
from ..errors import SurveyError

__all__ = [
    "EXTRAPOLATION_FIXES",
    "GAP_FACTOR",
    "LAG_ENDS",
    "LAG_INTERPOLATIONS",
    "RetimedTrack",
    "retime_by_distance",
    "retime_positions",
]

#: A step (in time, or in distance along track) longer than this many median steps is a
#: gap: positions are never interpolated across it.
GAP_FACTOR = 5.0
#: How positions are interpolated along the track: piecewise linear, or a cubic spline
#: per segment (segments of fewer than four fixes fall back to linear).
LAG_INTERPOLATIONS = ("linear", "cubic")
#: What a row whose shifted instant falls beyond its segment's end gets: ``"keep"`` its
#: logged position (still carrying the lag), or ``"extend"``: the track across a line
#: change the receiver logged through without a gap (its track is continuous in time
#: whatever the line labels say), else, at a real gap or the survey's ends, the track
#: extrapolated by a straight line through its last (first) fixes.
LAG_ENDS = ("keep", "extend")
#: The fixes (distinct instants) a segment's end is extrapolated from: a least-squares
#: line through the last (first) six. Fewer leave the fixes' noise 2.5 times larger a
#: lag's extent beyond the end; more bend less with the track (measured against the
#: simulator's truth on forward runs and turns, 10 Hz, lags 0.15-0.3 s).
EXTRAPOLATION_FIXES = 6


@dataclass(frozen=True, eq=False)
class RetimedTrack:
    """Positions re-timed along the track, row for row.

    Attributes
    ----------
    easting, northing : numpy.ndarray
        Position of every row (m): the track at the shifted instant (or distance) where
        that lies inside the row's segment, else the row's own position.
    upward : numpy.ndarray or None
        The same for the elevation (m) when one was given.
    retimed : numpy.ndarray of bool
        True where the row was moved to the track at the shifted instant.
    kept : numpy.ndarray of bool
        True where a row with a position (and time) kept its own position because the
        shifted instant fell beyond its segment's end or into a gap: those positions
        still carry the lag.
    bridged : numpy.ndarray of bool
        True where the shifted instant fell beyond the row's line but the track ran on
        into the next line without a gap (``ends="extend"``): interpolated across it.
    extrapolated : numpy.ndarray of bool
        True where the shifted instant fell beyond a real gap's or the survey's end and
        the position was extrapolated along the track's last fixes (``ends="extend"``).
    lag : float
        The shift applied: seconds (:func:`retime_positions`) or metres
        (:func:`retime_by_distance`).
    """

    easting: np.ndarray
    northing: np.ndarray
    upward: np.ndarray | None
    retimed: np.ndarray
    kept: np.ndarray
    lag: float
    bridged: np.ndarray | None = None
    extrapolated: np.ndarray | None = None


# --------------------------------------------------------------------------- re-timing


def as_column(name, values, n=None):
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SurveyError(
            f"{name} must hold numbers", column=name, fix=f"pass {name} as an array of floats"
        ) from None
    if array.ndim != 1 or (n is not None and array.shape[0] != n):
        raise SurveyError(
            f"{name} must be one value per row ({n if n is not None else 'a 1-D array'}), "
            f"got shape {array.shape}",
            column=name,
            fix="pass arrays of equal length, one value per row",
        )
    return array


def track_distance(east, north):
    """Distance travelled (m) at each row, summed over the fixes in recorded order (NaN: no fix)."""
    distance = np.full(east.shape[0], np.nan)
    idx = np.flatnonzero(np.isfinite(east) & np.isfinite(north))
    if idx.size:
        steps = np.hypot(np.diff(east[idx]), np.diff(north[idx]))
        distance[idx] = np.concatenate([[0.0], np.cumsum(steps)])
    return distance


def track_breaks(key, segment, gap_factor):
    """Where a new segment starts between consecutive sorted rows (bool, one per step)."""
    step = np.diff(key)
    positive = step[step > 0]
    limit = gap_factor * np.median(positive) if positive.size else np.inf
    brk = step > limit
    if segment is not None:
        brk |= segment[1:] != segment[:-1]
    return brk


def retime_sorted(key, columns, shift, brk, interpolation):
    """Shift rows along ``key`` (sorted, non-decreasing) within their segments.

    Returns the shifted columns and a mask of the rows that moved. Rows sharing one key
    in one segment count as one track point at their mean position.
    """
    label = np.concatenate([[0], np.cumsum(brk)])
    new_point = np.concatenate([[True], (np.diff(key) > 0) | brk])
    starts = np.flatnonzero(new_point)
    counts = np.diff(np.append(starts, key.size))
    knot = key[starts]
    knot_label = label[starts]
    values = [np.add.reduceat(c, starts) / counts for c in columns]
    # each segment's key range; a query inside it interpolates between its own points only
    first = np.concatenate([[0], np.flatnonzero(np.diff(knot_label)) + 1])
    last = np.append(first[1:] - 1, knot.size - 1)
    lo, hi = knot[first][label], knot[last][label]
    if shift == 0:
        return [c.copy() for c in columns], np.ones(key.size, bool)
    query = key + shift
    tol = 1e-9 * max(1.0, float(np.max(np.abs(key))) if key.size else 1.0)
    inside = (query >= lo - tol) & (query <= hi + tol) & (hi > lo)
    query = np.clip(query, lo, hi)
    out = [c.copy() for c in columns]
    if interpolation == "linear":
        for o, v in zip(out, values, strict=True):
            o[inside] = np.interp(query[inside], knot, v)
        return out, inside
    for f, e in zip(first, last, strict=True):
        rows = inside & (label == knot_label[f])
        if not rows.any():
            continue
        xk = knot[f : e + 1]
        for o, v in zip(out, values, strict=True):
            if xk.size >= 4:
                o[rows] = interpolate.CubicSpline(xk, v[f : e + 1])(query[rows])
            else:
                o[rows] = np.interp(query[rows], xk, v[f : e + 1])
    return out, inside


def extrapolate_ends(key, columns, shift, brk, rows, fixes=EXTRAPOLATION_FIXES):
    """Rows ``rows`` (beyond their segment's ends) extrapolated along the segment's end.

    ``key`` sorted, ``brk`` as for :func:`retime_sorted`; each row's ``key + shift`` is
    taken from a least-squares straight line through the ``fixes`` distinct instants at
    the end of its segment it lies beyond (each instant at its rows' mean position).
    Returns the columns and the rows moved (a segment of one instant is not moved).
    """
    label = np.concatenate([[0], np.cumsum(brk)])
    out = [c.copy() for c in columns]
    moved = np.zeros(key.size, bool)
    query = key + shift
    for seg in np.unique(label[rows]):
        members = np.flatnonzero(label == seg)
        knots, point = np.unique(key[members], return_inverse=True)
        if knots.size < 2:
            continue
        late = rows[members] & (query[members] > knots[-1])
        early = rows[members] & (query[members] < knots[0])
        for todo, use in ((members[late], knots[-fixes:]), (members[early], knots[:fixes])):
            if not todo.size:
                continue
            centre = use.mean()
            for o, c in zip(out, columns, strict=True):
                mean = np.bincount(point, c[members]) / np.bincount(point)
                mean = mean[np.searchsorted(knots, use)]
                slope, offset = np.polyfit(use - centre, mean, 1)
                o[todo] = offset + slope * (query[todo] - centre)
            moved[todo] = True
    return out, moved


def _extend(key, sub, shifted, inside, shift, gap_brk, interpolation):
    """Rows beyond their segment (``ends="extend"``): bridged, else extrapolated.

    Bridged across a line change logged without a gap; else (a real gap, the survey's
    ends) extrapolated. Returns the columns, bridged and extrapolated.
    """
    across, through = retime_sorted(key, sub, shift, gap_brk, interpolation)
    bridged = through & ~inside
    out = [np.where(bridged, a, s) for a, s in zip(across, shifted, strict=True)]
    rest = ~inside & ~bridged
    if not rest.any():
        return out, bridged, np.zeros(key.size, bool)
    ends, extrapolated = extrapolate_ends(key, sub, shift, gap_brk, rest)
    out = [np.where(extrapolated, e, o) for e, o in zip(ends, out, strict=True)]
    return out, bridged, extrapolated


def _retime(
    key, easting, northing, shift, *, upward, segment, gap_factor, interpolation, sort, ends="keep"
):
    n = easting.shape[0]
    columns = [easting, northing] + ([] if upward is None else [upward])
    valid = np.isfinite(key) & np.isfinite(easting) & np.isfinite(northing)
    idx = np.flatnonzero(valid)
    if sort:
        idx = idx[np.argsort(key[idx], kind="stable")]
    out = [c.copy() for c in columns]
    moved = np.zeros(n, bool)
    bridged, extrapolated = np.zeros(n, bool), np.zeros(n, bool)
    if idx.size:
        seg = None if segment is None else np.asarray(segment)[idx]
        brk = track_breaks(key[idx], seg, gap_factor)
        sub = [c[idx] for c in columns]
        if upward is not None:
            # a row without an elevation is no track point of the elevation: interpolate it
            # from its neighbours first, within the segment, so that it cannot break the track
            z = sub[2]
            if not np.isfinite(z).all() and np.isfinite(z).sum() >= 2:
                ok = np.isfinite(z)
                sub[2] = np.interp(key[idx], key[idx][ok], z[ok])
        shifted, inside = retime_sorted(key[idx], sub, float(shift), brk, interpolation)
        if ends == "extend" and shift != 0:
            gap_brk = track_breaks(key[idx], None, gap_factor)
            shifted, over, beyond = _extend(
                key[idx], sub, shifted, inside, float(shift), gap_brk, interpolation
            )
            bridged[idx], extrapolated[idx] = over, beyond
        for o, s in zip(out, shifted, strict=True):
            o[idx] = s
        if upward is not None:
            out[2][idx[~np.isfinite(upward[idx])]] = np.nan
        moved[idx] = inside
    kept = valid & ~moved & ~bridged & ~extrapolated
    return RetimedTrack(
        easting=out[0],
        northing=out[1],
        upward=None if upward is None else out[2],
        retimed=moved,
        kept=kept,
        lag=float(shift),
        bridged=bridged,
        extrapolated=extrapolated,
    )


def _check_common(gap_factor, interpolation, ends):
    gap_factor = check_number(
        "gap_factor", gap_factor, low=1.0, fix="pass a multiple of the median step, e.g. 5"
    )
    check_option("interpolation", interpolation, LAG_INTERPOLATIONS)
    check_option("ends", ends, LAG_ENDS)
    return gap_factor


def retime_positions(
    time,
    easting,
    northing,
    lag,
    *,
    upward=None,
    segment=None,
    gap_factor=GAP_FACTOR,
    interpolation="linear",
    ends="keep",
):
    """Give each reading the position the track had ``lag`` seconds after its time stamp.

    A receiver that reports late (``lag > 0``) logs with the reading at time t the
    antenna's position at t − lag; the reading's own position is the logged track at
    t + lag (``docs/conventions.md``, "Time"). The track is interpolated within its
    segment only: a new segment starts where the time step exceeds ``gap_factor`` times
    the median step, or where ``segment`` changes value. A row whose t + lag lies beyond
    its segment's ends keeps its position and is flagged in ``kept``; nothing is dropped.
    Rows are taken in time order whatever order they come in (files logged in reverse
    time order are handled); rows sharing a time stamp in one segment count as one track
    point at their mean position.

    Parameters
    ----------
    time : array_like
        Time stamp of each row (s); NaN where unknown (the row keeps its position).
    easting, northing : array_like
        Logged position of each row (m); NaN where the row has no fix.
    lag : float
        Receiver latency (s): positive when the position is reported late.
    upward : array_like, optional
        Logged elevation (m), re-timed with the position (it comes from the same fix).
    segment : array_like, optional
        Segment or line label per row; a change of label between consecutive rows (in
        time order) is a break.
    gap_factor : float
        A time step more than this many median steps is a gap (default :data:`GAP_FACTOR`).
    interpolation : {"linear", "cubic"}
        How the track is interpolated between fixes.
    ends : {"keep", "extend"}
        A row whose t + lag lies beyond its segment's end: ``"keep"`` its position
        (flagged ``kept``), or ``"extend"``: across a line change the receiver logged
        through without a gap (flagged ``bridged``), else extrapolated along the last
        :data:`EXTRAPOLATION_FIXES` fixes (``extrapolated``; at most ``|lag|`` beyond).

    Returns
    -------
    RetimedTrack

    Examples
    --------
    >>> t = [0.0, 0.1, 0.2, 0.3, 0.4]
    >>> r = retime_positions(t, [0.0, 0.05, 0.1, 0.15, 0.2], [0.0] * 5, 0.1)
    >>> r.easting.round(3).tolist(), r.kept.tolist()
    ([0.05, 0.1, 0.15, 0.2, 0.2], [False, False, False, False, True])
    >>> retime_positions(t, [0.0, 0.05, 0.1, 0.15, 0.2], [0.0] * 5, 0.1, ends="extend").easting
    array([0.05, 0.1 , 0.15, 0.2 , 0.25])
    """
    east = as_column("easting", easting)
    n = east.shape[0]
    north = as_column("northing", northing, n)
    key = as_column("time", time, n)
    up = None if upward is None else as_column("upward", upward, n)
    lag = check_number("lag", lag, unit=" s", fix="pass the receiver latency in seconds")
    gap_factor = _check_common(gap_factor, interpolation, ends)
    return _retime(
        key,
        east,
        north,
        lag,
        upward=up,
        segment=segment,
        gap_factor=gap_factor,
        interpolation=interpolation,
        sort=True,
        ends=ends,
    )


def retime_by_distance(
    easting,
    northing,
    lag_distance,
    *,
    upward=None,
    segment=None,
    gap_factor=GAP_FACTOR,
    interpolation="linear",
    ends="keep",
):
    """Shift each position ``lag_distance`` metres along the track (distance-triggered files).

    Without time stamps the lag is a distance: a late receiver logs a position
    ``lag_distance`` metres behind the reading, so the reading's own position lies that
    far further along the track (``lag_distance > 0``). Rows are taken in recorded order
    (the travel order); a step longer than ``gap_factor`` median steps, or a change of
    ``segment``, is a break, never interpolated across; rows whose shifted position would
    lie beyond their segment's ends keep their position and are flagged in ``kept``.

    Parameters
    ----------
    easting, northing : array_like
        Logged position of each row (m), in travel order; NaN where the row has no fix.
    lag_distance : float
        Shift along track (m): positive when the position is reported late.
    upward : array_like, optional
        Logged elevation (m), shifted with the position.
    segment : array_like, optional
        Segment or line label per row.
    gap_factor : float
        A step more than this many median steps is a gap.
    interpolation : {"linear", "cubic"}
        How the track is interpolated between fixes.
    ends : {"keep", "extend"}
        As for :func:`retime_positions`, with distance along track for time.

    Returns
    -------
    RetimedTrack

    Examples
    --------
    >>> r = retime_by_distance([0.0, 1.0, 2.0, 3.0], [0.0] * 4, 0.5)
    >>> r.easting.tolist(), r.kept.tolist()
    ([0.5, 1.5, 2.5, 3.0], [False, False, False, True])
    """
    east = as_column("easting", easting)
    n = east.shape[0]
    north = as_column("northing", northing, n)
    up = None if upward is None else as_column("upward", upward, n)
    lag_distance = check_number(
        "lag_distance", lag_distance, unit=" m", fix="pass the shift along track in metres"
    )
    gap_factor = _check_common(gap_factor, interpolation, ends)
    return _retime(
        track_distance(east, north),
        east,
        north,
        lag_distance,
        upward=up,
        segment=segment,
        gap_factor=gap_factor,
        interpolation=interpolation,
        sort=False,
        ends=ends,
    )
