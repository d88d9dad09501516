"""Backfitting: every pick group fitted jointly, on its data minus the other groups' model.

Lengths in metres, data in the instrument's unit (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..dipoles import fit_seeded
from ._group_map import GroupMap
from ._levels import level_window, remove_level
from ._neighbours import FixTree
from ._selection import distances_to, fit_position, keep_strong, nearest_point

__all__ = ["backfit_channel", "fit_group", "model_near", "sweep_layers", "window"]


def window(east, north, ok, centres, radius, tree=None):
    """Indices of the usable data (``ok``) within ``radius`` (m) of any of ``centres``.

    ``tree``: a :class:`FixTree` of these ``east``, ``north`` and ``ok``, to look the
    points up in O(log n) instead of measuring the distance to every datum (same result).
    """
    if tree is not None:
        return tree.window(centres, radius)
    near = np.zeros(east.shape, bool)
    for e0, n0 in centres:
        near |= np.hypot(east - e0, north - n0) <= radius
    return np.flatnonzero(near & ok)


def fit_group(task):
    """Fit one group's window jointly: a dipole seeded at each seed, then BIC prunes or adds.

    ``task`` is a dict (a pure, self-seeded task: it may run in any thread or on a
    cluster): ``kind``, the window's ``east``, ``north`` (m), ``data`` and ``sd`` (per
    datum, weights the fit when ``settings.weighted(kind)``), ``height`` (m), ``seeds``
    (rows of easting, northing), ``radius`` (m), ``seed``, ``fit_kwargs``, ``noise`` and
    ``settings``; up to ``settings.max_extra`` dipoles are added. Returns the physical,
    clearly-above-noise dipoles (:func:`processing.anomalies.keep_strong`) within
    ``radius`` of a seed.
    """
    settings, kind, height = task["settings"], task["kind"], task["height"]
    e, n, seeds = task["east"], task["north"], task["seeds"]
    if e.size < settings.min_window_points:
        return []
    result = fit_seeded(
        kind,
        e,
        n,
        np.full(e.size, float(height)),
        task["data"],
        seeds,
        max_extra=settings.max_extra,
        seed=task["seed"],
        noise=task["sd"] if settings.weighted(kind) else None,
        **task["fit_kwargs"],
    )
    # one drifted off to the window's edge fits a neighbour's tail
    inside = [fit for fit in result.dipoles if distances_to(seeds, fit).min() <= task["radius"]]
    return keep_strong(inside, e, n, height, task["noise"], settings)


def model_near(fits, east, north, height, index, reach, tree=None):
    """Sum of the fits' predictions at the points ``index`` (each within ``reach`` m of it).

    ``tree``: a :class:`FixTree` holding the points ``index`` (sorted), to find each
    fit's points in O(log n) instead of measuring the distance to all of ``index``.
    """
    total = np.zeros(index.size)
    e, n = east[index], north[index]
    for fit in fits:
        fe, fn = fit_position(fit)
        if tree is not None:
            near = tree.near(index, (fe, fn), reach)
            if near.size:
                total[near] += fit.predict(e[near], n[near], float(height))
            continue
        near = np.hypot(e - fe, n - fn) <= reach
        if near.any():
            total[near] += fit.predict(e[near], n[near], float(height))
    return total


def _seeds(current, picks, settings):
    """A group's seeds: its current dipoles, and any pick none of them explains."""
    if not current:
        return picks
    at = np.array([fit_position(f) for f in current])
    far = [p for p in picks if np.hypot(*(at - p).T).min() > settings.dedupe_distance]
    return np.vstack([at, *far]) if far else at


def _fits_near(owners, tree, centres, distance, skip):
    """Indices (sorted) of the fits within ``distance`` (m) of any centre, not owned by ``skip``."""
    if tree is None:
        return []
    found = set()
    for c in centres:
        found.update(tree.query_ball_point((float(c[0]), float(c[1])), distance))
    return [k for k in sorted(found) if owners[k] != skip]


def sweep_layers(ids, seeds, picks, distance):
    """Layers of groups that can be fitted at once, in an order that changes no fit.

    Group ``g``'s data depend on group ``h``'s fits only if a seed of ``h`` (its fits lie
    within the window radius of one) is within ``distance`` (2 radii + the model reach) of
    a pick of ``g``, or the other way round. Each group's layer is one more than the
    highest of its lower-numbered neighbours', so fitting the layers in turn, each layer's
    groups in parallel, lets every group see exactly what fitting them one after another
    in group order would (Gauss-Seidel): its lower neighbours refitted, its higher ones
    not yet.

    Parameters
    ----------
    ids : sequence of int
        The group ids, in increasing order.
    seeds, picks : dict of int to ndarray
        Each group's seeds and picks (rows of easting, northing; m).
    distance : float
        The reach (m) beyond which groups cannot touch each other's data.

    Returns
    -------
    list of list of int
        The layers, each a list of group ids in increasing order.

    Examples
    --------
    >>> at = {0: np.array([[0.0, 0.0]]), 1: np.array([[1.0, 0.0]]), 2: np.array([[9.0, 0.0]])}
    >>> sweep_layers([0, 1, 2], at, at, 2.0)
    [[0, 2], [1]]
    """
    ids = list(ids)
    if not ids:
        return []
    owner_s = np.concatenate([np.full(len(seeds[g]), g) for g in ids])
    owner_p = np.concatenate([np.full(len(picks[g]), g) for g in ids])
    s_tree = cKDTree(np.vstack([seeds[g] for g in ids]).reshape(-1, 2))
    p_tree = cKDTree(np.vstack([picks[g] for g in ids]).reshape(-1, 2))
    lower = {g: set() for g in ids}
    for k, near in enumerate(s_tree.query_ball_tree(p_tree, distance)):
        for j in near:
            a, b = int(owner_s[k]), int(owner_p[j])
            if a != b:
                lower[max(a, b)].add(min(a, b))
    layer = {}
    for g in ids:
        layer[g] = 1 + max((layer[h] for h in lower[g]), default=-1)
    out = [[] for _ in range(1 + max(layer.values()))]
    for g in ids:
        out[layer[g]].append(g)
    return out


def backfit_channel(
    kind,
    east,
    north,
    height,
    clean,
    found,
    *,
    radius,
    noise,
    sd,
    fit_kwargs,
    sweeps,
    settings,
    line=None,
    running_level=False,
    start=((), 0.0),
    groups=None,
    tree=None,
    tick=None,
):
    """Fit every pick group, backfitting the groups and the background level in turn.

    A group is a chain of picks whose windows (data within ``radius`` of a pick)
    overlap; its picks seed one joint fit (:func:`processing.dipoles.fit_seeded`:
    two targets under one pick get a dipole each, a pick the data do not need is
    pruned, both by BIC). Deep targets reach past their group's window, so each
    sweep refits every group on its data minus the other groups' model (within
    ``settings.model_reach``), seeded at its current dipoles, then re-estimates the
    background level from what all the fits leave (the level first removed is
    lifted by dense anomalies).

    A sweep fits the groups as if one after another in group order (each sees the
    groups before it refitted, those after it not yet: Gauss-Seidel), but the groups that
    cannot touch each other's data are fitted at once (:func:`sweep_layers`), each seeded
    by ``1000 * sweep + group``: the fits do not depend on where or in which order the
    groups run (``groups``), and are those of fitting them one after another.

    The level is re-estimated per line when ``line`` labels are given (drift between
    lines; with ``running_level``, along each line too, over ``settings.level_length``:
    :func:`processing.anomalies.remove_level`), from the residual: over dense anomalies a line's raw
    readings hold too little background for its level, its residual does not.

    ``start`` is (fits, level) of an earlier call: its fits join the group of their
    nearest pick and seed it. ``groups`` is a :class:`GroupMap` (None: one after
    another in this thread), ``tree`` the :class:`FixTree` of the usable data (None:
    built here), and ``tick()`` is called once per group fitted.

    Returns
    -------
    (list of DipoleFit, ndarray)
        The fits and the level (per datum) removed on top of ``clean``.
    """
    reach = settings.model_reach
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    tree = FixTree(east, north, ok) if tree is None else tree
    groups = GroupMap(workers=1) if groups is None else groups
    labels = found.group_id.to_numpy(int)
    picks = np.column_stack([found.easting.to_numpy(float), found.northing.to_numpy(float)])
    ids = np.unique(labels)
    fits = {int(g): [] for g in ids}
    # each group's picks, in one pass rather than one per group
    by_group = np.argsort(labels, kind="stable")
    bounds = np.cumsum(np.bincount(labels)[ids])[:-1] if ids.size else []
    members = dict(zip(ids.tolist(), np.split(by_group, bounds)[: ids.size], strict=True))
    earlier, level = start
    level = np.zeros(east.shape) + level
    for fit in earlier:
        fits[int(labels[nearest_point(picks, fit)])].append(fit)
    # a fit within reach of a window point is within radius + reach of one of its picks
    distance = (radius + reach) * (1 + 1e-9)
    for sweep in range(sweeps):
        seeds = {g: _seeds(fits[g], picks[members[g]], settings) for g in fits}
        own = {g: picks[members[g]] for g in fits}
        layers = sweep_layers(list(fits), seeds, own, (2 * radius + reach) * (1 + 1e-9))
        for layer in layers:
            flat = [(g, f) for g, group in fits.items() for f in group]
            owners = np.array([g for g, _ in flat], int)
            positions = np.array([fit_position(f) for _, f in flat], float).reshape(-1, 2)
            near_fits = cKDTree(positions) if flat else None
            tasks = []
            for g in layer:
                index = tree.window(picks[members[g]], radius)
                near = _fits_near(owners, near_fits, picks[members[g]], distance, g)
                others = [flat[k][1] for k in near]
                data = (
                    clean[index]
                    - level[index]
                    - model_near(others, east, north, height, index, reach, tree)
                )
                tasks.append(
                    {
                        "kind": kind,
                        "east": east[index],
                        "north": north[index],
                        "height": height,
                        "data": data,
                        "sd": sd[index],
                        "seeds": seeds[g],
                        "radius": radius,
                        "seed": 1000 * sweep + g,
                        "fit_kwargs": fit_kwargs,
                        "noise": noise,
                        "settings": settings,
                    }
                )
            for g, result in zip(layer, groups.map(fit_group, tasks, tick), strict=True):
                # a dipole nearer another group's pick is that group's target seen from
                # the edge of this window: the other group fits it
                fits[g] = [f for f in result if labels[nearest_point(picks, f)] == g]
        index = tree.usable
        everything = [f for group in fits.values() for f in group]
        residual = (
            clean[index]
            - level[index]
            - model_near(everything, east, north, height, index, reach, tree)
        )
        labels_of_line = None if line is None else np.asarray(line)[index]
        run = None  # one level per line, or one running along it (a towed array's)
        if running_level:
            run = level_window(east[index], north[index], settings.level_length, labels_of_line)
        level[index] += residual - remove_level(residual, line=labels_of_line, window=run)
    return [f for group in fits.values() for f in group], level
