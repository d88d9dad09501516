"""Picks and their groups: picks whose fit windows overlap are fitted jointly.

Single-linkage groups by scipy's ``cKDTree`` and connected components. Lengths in
metres (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ._settings import settings_or_default
from ._targets import pick

__all__ = ["group_labels", "join_picks", "link_picks", "pick_anomalies"]


def group_labels(easting, northing, radius):
    """Label picks whose fit windows overlap (closer than 2 radius) with one group id.

    The groups are the connected components of the graph of such pairs; they are
    numbered in the order of their first pick.

    Examples
    --------
    >>> group_labels(np.array([0.0, 5.0, 0.5, 1.2]), np.zeros(4), 0.4).tolist()
    [0, 1, 0, 0]
    """
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    n = east.size
    if n == 0:
        return np.zeros(0, int)
    # a hair wider than the rule, which the exact distances below then apply strictly
    pairs = cKDTree(np.column_stack([east, north])).query_pairs(
        2 * radius * (1 + 1e-9), output_type="ndarray"
    )
    i, j = pairs[:, 0], pairs[:, 1]
    close = np.hypot(east[i] - east[j], north[i] - north[j]) < 2 * radius
    graph = coo_matrix((np.ones(int(close.sum())), (i[close], j[close])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(int)


def link_picks(found, distance):
    """Group ids of picks (a table) chained by gaps under ``distance`` (m)."""
    return group_labels(found.easting.to_numpy(), found.northing.to_numpy(), 0.5 * distance)


def join_picks(found, more, distance):
    """Group ids of new picks: their nearest old pick's if closer than ``distance``, else new.

    Old groups are never merged: a residual pick between two groups would otherwise
    chain them into one large joint fit. New picks not joined are linked among
    themselves (:func:`link_picks`) into groups numbered after the old ones.
    """
    pe, pn = found.easting.to_numpy(float), found.northing.to_numpy(float)
    fresh = link_picks(more, distance) + (int(found.group_id.max()) + 1 if len(found) else 0)
    out = fresh.copy()
    if not pe.size or not len(more):
        return out
    me, mn = more.easting.to_numpy(float), more.northing.to_numpy(float)
    # the old picks within a hair more than distance of each new one, the nearest by the
    # exact distance (the first of equals, as argmin over all of them would choose)
    candidates = cKDTree(np.column_stack([pe, pn])).query_ball_point(
        np.column_stack([me, mn]), distance * (1 + 1e-9)
    )
    old = found.group_id.to_numpy(int)
    for k, near in enumerate(candidates):
        if not near:
            continue
        near = np.sort(np.asarray(near, dtype=np.intp))
        gap = np.hypot(pe[near] - me[k], pn[near] - mn[k])
        if gap.min() < distance:
            out[k] = int(old[near[int(np.argmin(gap))]])
    return out


def pick_anomalies(kind, channel, grid, noise, *, settings=None):
    """Pick a channel's grid and group the picks whose fit windows overlap.

    Parameters
    ----------
    kind : {"emi", "mag"}
        Channel kind.
    channel : str
        Channel name (a column of the result).
    grid : Grid
        The channel's grid (:func:`processing.anomalies.grid_channel`).
    noise : float
        Instrument noise standard deviation (data units).
    settings : AnomalySettings, optional
        ``n_sigma`` (threshold), ``emi_separation``; picks closer than
        ``group_distance`` window radii (:meth:`AnomalySettings.window_radius`) are one
        group. None: the defaults.

    Returns
    -------
    pandas.DataFrame
        ``kind``, ``channel``, then the columns of :func:`processing.anomalies.pick`
        and ``group_id``.
    """
    settings = settings_or_default(settings)
    found = pick(
        grid, kind=kind, noise=noise, n_sigma=settings.n_sigma, **settings.pick_options(kind)
    )
    found["group_id"] = link_picks(found, settings.group_distance * settings.window_radius(kind))
    found.insert(0, "channel", channel)
    found.insert(0, "kind", kind)
    return found
