"""Backfitting: every pick group fitted jointly, on its data minus the other groups' model.

Lengths in metres, data in the instrument's unit (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np

from ..dipoles import fit_seeded
from ._levels import level_window, remove_level
from ._selection import distances_to, fit_position, keep_strong, nearest_point

__all__ = ["backfit_channel", "fit_group", "model_near", "window"]


def window(east, north, ok, centres, radius):
    """Indices of the usable data (``ok``) within ``radius`` (m) of any of ``centres``."""
    near = np.zeros(east.shape, bool)
    for e0, n0 in centres:
        near |= np.hypot(east - e0, north - n0) <= radius
    return np.flatnonzero(near & ok)


def fit_group(
    kind, east, north, height, data, index, seeds, *, radius, seed, fit_kwargs, noise, sd, settings
):
    """Fit one group's window jointly: a dipole seeded at each seed, then BIC prunes or adds.

    ``data`` are the window's (the points ``index``); ``sd`` (per datum, all data)
    weights the fit when ``settings.weighted(kind)``; up to ``settings.max_extra``
    dipoles are added. Returns the physical, clearly-above-noise dipoles
    (:func:`processing.anomalies.keep_strong`) within ``radius`` of a seed.
    """
    if index.size < settings.min_window_points:
        return []
    e, n = east[index], north[index]
    result = fit_seeded(
        kind,
        e,
        n,
        np.full(index.size, float(height)),
        data,
        seeds,
        max_extra=settings.max_extra,
        seed=seed,
        noise=sd[index] if settings.weighted(kind) else None,
        **fit_kwargs,
    )
    # one drifted off to the window's edge fits a neighbour's tail
    inside = [fit for fit in result.dipoles if distances_to(seeds, fit).min() <= radius]
    return keep_strong(inside, e, n, height, noise, settings)


def model_near(fits, east, north, height, index, reach):
    """Sum of the fits' predictions at the points ``index`` (each within ``reach`` m of it)."""
    total = np.zeros(index.size)
    e, n = east[index], north[index]
    for fit in fits:
        fe, fn = fit_position(fit)
        near = np.hypot(e - fe, n - fn) <= reach
        if near.any():
            total[near] += fit.predict(e[near], n[near], float(height))
    return total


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
):
    """Fit every pick group, backfitting the groups and the background level in turn.

    A group is a chain of picks whose windows (data within ``radius`` of a pick)
    overlap; its picks seed one joint fit (:func:`processing.dipoles.fit_seeded`:
    two targets under one pick get a dipole each, a pick the data do not need is
    pruned, both by BIC). Deep targets reach past their group's window, so each
    sweep refits every group on its data minus the other groups' current model
    (within ``settings.model_reach``), seeded at its current dipoles, then
    re-estimates the background level from what all the fits leave (the level first
    removed is lifted by dense anomalies).

    The level is re-estimated per line when ``line`` labels are given (drift between
    lines; with ``running_level``, along each line too, over ``settings.level_length``:
    :func:`processing.anomalies.remove_level`), from the residual: over dense anomalies a line's raw
    readings hold too little background for its level, its residual does not.

    ``start`` is (fits, level) of an earlier call: its fits join the group of their
    nearest pick and seed it.

    Returns
    -------
    (list of DipoleFit, ndarray)
        The fits and the level (per datum) removed on top of ``clean``.
    """
    reach = settings.model_reach
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    labels = found.group_id.to_numpy(int)
    picks = np.column_stack([found.easting.to_numpy(float), found.northing.to_numpy(float)])
    fits = {int(g): [] for g in np.unique(labels)}
    earlier, level = start
    level = np.zeros(east.shape) + level
    for fit in earlier:
        fits[int(labels[nearest_point(picks, fit)])].append(fit)
    for sweep in range(sweeps):
        for g in fits:
            seeds = picks[labels == g]
            index = window(east, north, ok, seeds, radius)
            others = [f for h, group in fits.items() if h != g for f in group]
            data = (
                clean[index] - level[index] - model_near(others, east, north, height, index, reach)
            )
            if fits[g]:
                # the dipoles found, and any pick none of them explains
                current = np.array([fit_position(f) for f in fits[g]])
                far = [
                    p for p in seeds if np.hypot(*(current - p).T).min() > settings.dedupe_distance
                ]
                seeds = np.vstack([current, *far]) if far else current
            fits[g] = fit_group(
                kind,
                east,
                north,
                height,
                data,
                index,
                seeds,
                radius=radius,
                seed=1000 * sweep + g,
                fit_kwargs=fit_kwargs,
                noise=noise,
                sd=sd,
                settings=settings,
            )
            # a dipole nearer another group's pick is that group's target seen from
            # the edge of this window: the other group fits it
            fits[g] = [f for f in fits[g] if labels[nearest_point(picks, f)] == g]
        index = np.flatnonzero(ok)
        everything = [f for group in fits.values() for f in group]
        residual = (
            clean[index] - level[index] - model_near(everything, east, north, height, index, reach)
        )
        labels_of_line = None if line is None else np.asarray(line)[index]
        run = None  # one level per line, or one running along it (a towed array's)
        if running_level:
            run = level_window(east[index], north[index], settings.level_length, labels_of_line)
        level[index] += residual - remove_level(residual, line=labels_of_line, window=run)
    return [f for group in fits.values() for f in group], level
