"""The passes of a survey and what the field QC measures along and across them.

A *pass* is a run of consecutive readings (in recorded order, one sensor's rows at a
time) that have a position, on one survey line, not on a turn, with no logging gap in
between: :func:`survey_passes`. Along-track sample spacing and speed are taken between
consecutive readings of one pass (:func:`along_track_steps`), never across a gap, a line
change or a turn; the line spacing is the distance from each fix of a pass to the
nearest fix of the neighbouring pass on either side (:func:`neighbour_distances`).
Distances in metres, times in seconds (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

__all__ = ["along_track_steps", "long_passes", "neighbour_distances", "survey_passes"]

#: A time step more than this many median steps is a logging gap (as for re-timing).
GAP_FACTOR = 5.0
#: Along-track span (m) over which a fix's direction of travel is taken.
DIRECTION_SPAN_M = 1.0


def _time_gaps(time, rows):
    """True at a row (of ``rows``) whose time step from the previous row is a gap."""
    t = np.asarray(time, float)[rows]
    dt = np.diff(t)
    positive = dt[np.isfinite(dt) & (dt > 0)]
    limit = GAP_FACTOR * np.median(positive) if positive.size else np.inf
    gap = np.zeros(rows.size, bool)
    gap[1:] = np.isfinite(dt) & ((dt > limit) | (dt < 0))
    return gap


def survey_passes(easting, northing, *, line=None, sensor=None, time=None, turning=None,
                  max_step_m=np.inf):  # fmt: skip
    """A pass label per row: runs of positioned, non-turning readings of one line.

    Parameters
    ----------
    easting, northing : array_like
        Positions (m), NaN where a row has none.
    line, sensor : array_like, optional
        Survey-line label and towed-array sensor per row; a pass never spans two of
        either (rows of the line ``""`` belong to no pass).
    time : array_like, optional
        Time per row (s): a step over :data:`GAP_FACTOR` median steps, or backwards,
        ends a pass.
    turning : array_like of bool, optional
        Rows on a turn (the decoded motion state ``turn``): in no pass, and they end one.
    max_step_m : float
        A step between positioned readings longer than this (m) ends a pass.

    Returns
    -------
    numpy.ndarray of int
        Pass number per row (0, 1, ...), -1 for rows in no pass. Rows are taken in
        recorded order within each sensor.

    Examples
    --------
    >>> e = [0.0, 0.1, 0.2, float("nan"), 0.3, 0.0, 0.1]
    >>> survey_passes(e, [0.0] * 7, line=[1, 1, 1, 1, 1, 2, 2]).tolist()
    [0, 0, 0, -1, 0, 1, 1]
    """
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    n = east.size
    usable = np.isfinite(east) & np.isfinite(north)
    if turning is not None:
        usable &= ~np.asarray(turning, bool)
    if line is not None:
        usable &= pd.Series(np.asarray(line, dtype=object)).astype(str).to_numpy() != ""
    out = np.full(n, -1, dtype=np.int64)
    groups = [np.arange(n)]
    if sensor is not None:
        codes = pd.factorize(pd.Series(np.asarray(sensor, dtype=object)))[0]
        groups = [np.flatnonzero(codes == k) for k in np.unique(codes)]
    line_codes = None if line is None else pd.factorize(pd.Series(np.asarray(line, object)))[0]
    turns = None if turning is None else np.asarray(turning, bool)
    next_pass = 0
    for rows in groups:
        kept = rows[usable[rows]]
        if not kept.size:
            continue
        starts = np.zeros(kept.size, bool)
        starts[0] = True
        if turns is not None:  # a turn row of this sensor between two kept rows
            count = np.cumsum(turns[rows])[usable[rows]]
            starts[1:] |= count[1:] != count[:-1]
        if line_codes is not None:
            starts[1:] |= line_codes[kept][1:] != line_codes[kept][:-1]
        if time is not None:
            starts |= _time_gaps(time, kept)
        step = np.hypot(np.diff(east[kept]), np.diff(north[kept]))
        starts[1:] |= step > max_step_m
        labels = np.cumsum(starts) - 1 + next_pass
        out[kept] = labels
        next_pass = int(labels[-1]) + 1
    return out


def along_track_steps(easting, northing, passes, time=None):
    """Distance (m) and time (s) between consecutive readings of each pass.

    Parameters
    ----------
    easting, northing : array_like
        Positions (m).
    passes : array_like of int
        :func:`survey_passes`' labels (-1: in no pass).
    time : array_like, optional
        Time per row (s).

    Returns
    -------
    spacing : numpy.ndarray
        One step per pair of consecutive readings of one pass (m).
    duration : numpy.ndarray or None
        The time between them (s), None without ``time``.

    Examples
    --------
    >>> along_track_steps([0.0, 0.1, 0.3, 5.0], [0.0] * 4, [0, 0, 0, 1], [0, 1, 2, 3])
    (array([0.1, 0.2]), array([1., 1.]))
    """
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    passes = np.asarray(passes)
    rows = np.flatnonzero(passes >= 0)
    # a pass's rows are consecutive in its sensor's order, so sort stably by pass
    rows = rows[np.argsort(passes[rows], kind="stable")]
    same = passes[rows][1:] == passes[rows][:-1]
    a, b = rows[:-1][same], rows[1:][same]
    spacing = np.hypot(east[b] - east[a], north[b] - north[a])
    if time is None:
        return spacing, None
    t = np.asarray(time, float)
    return spacing, t[b] - t[a]


def long_passes(easting, northing, passes, min_length_m):
    """``passes`` with the passes shorter than ``min_length_m`` (m along track) set to -1.

    The few fixes left between a decoded turn and the line change, or a stop's jitter,
    are no pass to measure a line spacing from or to.

    Examples
    --------
    >>> long_passes([0.0, 0.5, 1.5, 0.0, 0.2], [0.0] * 5, [0, 0, 0, 1, 1], 1.0).tolist()
    [0, 0, 0, -1, -1]
    """
    passes = np.asarray(passes).copy()
    spacing, _ = along_track_steps(easting, northing, passes)
    rows = np.flatnonzero(passes >= 0)
    rows = rows[np.argsort(passes[rows], kind="stable")]
    same = passes[rows][1:] == passes[rows][:-1]
    length = pd.Series(spacing).groupby(passes[rows][1:][same]).sum()
    short = ~np.isin(passes, length.index[length >= min_length_m].to_numpy())
    passes[short] = -1
    return passes


def _directions(east, north, span):
    """Unit direction of travel at each fix of one pass, over about ``span`` metres."""
    n = east.size
    if n < 2:
        return np.full((n, 2), np.nan)
    step = np.median(np.hypot(np.diff(east), np.diff(north)))
    m = int(np.clip(np.ceil(0.5 * span / step) if step > 0 else 1, 1, n - 1))
    idx = np.arange(n)
    ahead, behind = np.minimum(idx + m, n - 1), np.maximum(idx - m, 0)
    d = np.column_stack([east[ahead] - east[behind], north[ahead] - north[behind]])
    norm = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        return d / norm[:, None]


def _nearest_within(tree, points, todo, best, search_m):
    """The nearest fix of ``tree`` to each ``points[todo]`` that could improve its ``best``.

    A fix is asked only as far as its worse side's best so far (a few scalar bounds, as
    cKDTree takes one per query, halving from ``search_m``): a farther fix cannot improve
    either side, and a bounded query stops early. Returns the fixes with a hit, the
    distances (m) and the indices into the tree.
    """
    need = np.minimum(best[todo].max(axis=1), search_m)
    levels = search_m * 0.5 ** np.arange(8)
    # the smallest level not below each fix's need
    level = np.clip(np.searchsorted(-levels, -need, side="right") - 1, 0, levels.size - 1)
    rows, dist, index = [], [], []
    for k in np.unique(level):
        ask = todo[level == k]
        d, i = tree.query(points[ask], k=1, distance_upper_bound=levels[k])
        hit = np.isfinite(d)
        rows.append(ask[hit])
        dist.append(d[hit])
        index.append(i[hit])
    return np.concatenate(rows), np.concatenate(dist), np.concatenate(index)


def neighbour_distances(easting, northing, passes, *, search_m=5.0):
    """Distance from each fix of a pass to the nearest fix of the neighbouring passes.

    For a fix of a pass, every other pass's nearest fix is looked up (a
    :class:`scipy.spatial.cKDTree` per pass; only passes with a fix within ``search_m``
    are tried, nearest first, and only for the fixes they can still improve). That fix
    counts when it lies across the track (at least as far across as along the fix's
    direction of travel, within 45° of the normal), on the left or the right; the
    neighbour on a side is the nearest such pass. The survey's edge has none.

    Parameters
    ----------
    easting, northing : array_like
        Positions (m).
    passes : array_like of int
        :func:`survey_passes`' labels (-1: in no pass).
    search_m : float
        Farthest a neighbouring pass's fix may be (m).

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        Per row, the distance (m) to the neighbouring pass on the left and on the right
        of the direction of travel; NaN where there is none (and on rows in no pass).

    Examples
    --------
    >>> e = np.tile(np.arange(0.0, 5.0, 0.1), 3)
    >>> n = np.repeat([0.0, 0.5, 1.5], 50)
    >>> d = neighbour_distances(e, n, np.repeat([0, 1, 2], 50))
    >>> np.nanmedian(d[50:100], axis=0).round(2).tolist()  # the middle pass: 0.5 right, 1.0 left
    [1.0, 0.5]
    """
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    passes = np.asarray(passes)
    out = np.full((east.size, 2), np.nan)
    labels = np.unique(passes[passes >= 0])
    members = {k: np.flatnonzero(passes == k) for k in labels}
    points = {k: np.column_stack([east[r], north[r]]) for k, r in members.items()}
    trees = {k: cKDTree(p) for k, p in points.items()}
    # candidate neighbours of each pass: passes with a fix within search_m of one of its
    # fixes, found on a thinned copy (every fix within `thin` of a kept one)
    thin = 0.25 * search_m
    thinned = {}
    for k, p in points.items():
        keep = np.unique(np.floor(p / thin).astype(np.int64), axis=0, return_index=True)[1]
        thinned[k] = p[keep]
    if not thinned:
        return out
    all_thinned = np.concatenate(list(thinned.values()))
    thinned_pass = np.concatenate([np.full(len(v), k) for k, v in thinned.items()])
    global_tree = cKDTree(all_thinned)
    # every fix lies within one cell diagonal of its cell's kept fix
    slack = np.sqrt(2.0) * thin
    for k in labels:
        rows, p = members[k], points[k]
        found = global_tree.query_ball_point(thinned[k], search_m + 2 * slack)
        near = np.unique(thinned_pass[np.concatenate([np.asarray(f, int) for f in found])])
        near = near[near != k]
        if not near.size:
            continue
        # nearest candidates first: a pass that cannot beat a fix's best is not asked for it
        lower = [max(0.0, float(trees[k].query(thinned[j], k=1)[0].min()) - slack) for j in near]
        direction = _directions(p[:, 0], p[:, 1], DIRECTION_SPAN_M)
        left = np.column_stack([-direction[:, 1], direction[:, 0]])
        best = np.full((rows.size, 2), np.inf)
        for j, low in sorted(zip(near, lower, strict=True), key=lambda item: item[1]):
            todo = np.flatnonzero(best.max(axis=1) > low)
            if not todo.size:
                break
            todo, d, idx = _nearest_within(trees[j], p, todo, best, search_m)
            offset = points[j][idx] - p[todo]
            across = np.einsum("ij,ij->i", offset, left[todo])
            along = np.einsum("ij,ij->i", offset, direction[todo])
            side = np.where(across > 0, 0, 1)
            ok = np.abs(across) >= np.abs(along)
            todo, d, side = todo[ok], d[ok], side[ok]
            best[todo, side] = np.minimum(best[todo, side], d)
        best[~np.isfinite(best)] = np.nan
        out[rows] = best
    return out
