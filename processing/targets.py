"""Anomaly picking on grids: :func:`pick`."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import SurveyError

__all__ = ["DEFAULT_SEPARATION", "pick", "robust_threshold"]

#: Two picks closer than this (m) are one anomaly, unless told otherwise.
DEFAULT_SEPARATION = 0.5


def robust_threshold(values, n_mad=6.0):
    """Background median plus ``n_mad`` robust standard deviations (1.4826 MAD).

    Examples
    --------
    >>> float(robust_threshold([0.0, 1.0, 2.0, 1.0, 100.0], n_mad=2))
    3.9652
    """
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    med = np.median(v)
    return med + n_mad * 1.4826 * np.median(np.abs(v - med))


def pick(grid, *, threshold=None, min_separation=DEFAULT_SEPARATION, absolute=False):
    """Pick anomaly peaks on a grid.

    A peak is a cell that is the largest within ``min_separation`` of it and
    exceeds ``threshold``.

    Parameters
    ----------
    grid : Grid
        The gridded channel.
    threshold : float, optional
        Minimum peak value (grid units); default :func:`robust_threshold` of
        the grid (median + 6 robust standard deviations).
    min_separation : float
        Peaks closer than this (m) are merged into the larger one.
    absolute : bool
        Pick on |value − median| (magnetic anomalies have two signs).

    Returns
    -------
    pandas.DataFrame
        One row per anomaly, strongest first: ``anomaly_id``, ``easting``,
        ``northing`` (m), ``value`` (grid units, signed), ``row``, ``col``.

    Examples
    --------
    >>> from processing.gridding import Grid
    >>> v = np.zeros((11, 11)); v[3, 4] = 5.0; v[8, 8] = 2.0
    >>> g = Grid(v, np.arange(11.0), np.arange(10.0, -1, -1), 1.0)
    >>> pick(g, threshold=1.0, min_separation=2.0)[["easting", "northing", "value"]].values.tolist()
    [[4.0, 7.0, 5.0], [8.0, 2.0, 2.0]]
    """
    from scipy import ndimage

    if not (np.isfinite(min_separation) and min_separation > 0):
        raise SurveyError(
            f"min_separation must be > 0 (m), got {min_separation!r}", fix="pass e.g. 0.5"
        )
    values = np.asarray(grid.values, float)
    med = np.nanmedian(values)
    score = np.abs(values - med) if absolute else values
    if threshold is None:
        threshold = robust_threshold(score)
    radius = max(1, int(round(min_separation / grid.spacing)))
    yy, xx = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    footprint = (xx**2 + yy**2) <= radius**2
    filled = np.where(np.isfinite(score), score, -np.inf)
    local_max = ndimage.maximum_filter(filled, footprint=footprint, mode="constant", cval=-np.inf)
    rows, cols = np.nonzero((filled == local_max) & (filled > threshold))
    order = np.argsort(-filled[rows, cols], kind="stable")
    rows, cols = rows[order], cols[order]
    # plateaus give several equal maxima: keep the first of each cluster
    keep = []
    for r, c in zip(rows, cols, strict=True):
        if all((r - kr) ** 2 + (c - kc) ** 2 > radius**2 for kr, kc in keep):
            keep.append((r, c))
    rows = np.array([k[0] for k in keep], dtype=int)
    cols = np.array([k[1] for k in keep], dtype=int)
    return pd.DataFrame(
        {
            "anomaly_id": np.arange(len(rows)),
            "easting": grid.easting[cols] if len(cols) else np.array([], float),
            "northing": grid.northing[rows] if len(rows) else np.array([], float),
            "value": values[rows, cols] if len(rows) else np.array([], float),
            "row": rows,
            "col": cols,
        }
    )
