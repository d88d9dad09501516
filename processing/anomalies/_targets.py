"""Anomaly picking on grids: :func:`pick`."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import SurveyError

__all__ = [
    "DEFAULT_N_SIGMA",
    "DEFAULT_SEPARATION",
    "PAIR_DISTANCE",
    "PICK_KINDS",
    "background_level",
    "merge_lobes",
    "noise_level",
    "pick",
    "robust_threshold",
]

#: Two picks closer than this (m) are one anomaly, unless told otherwise.
DEFAULT_SEPARATION = 0.5
#: Default threshold of :func:`pick`: this many noise standard deviations above the
#: background level.
DEFAULT_N_SIGMA = 6.0
#: A magnetic lobe within this distance (m) of a stronger lobe of the other sign is
#: taken as the same dipole's (see :func:`merge_lobes`).
PAIR_DISTANCE = 1.5
#: What :func:`pick` can be told the grid holds.
PICK_KINDS = ("emi", "mag")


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


def background_level(values, n_clip=3.0, max_iter=50):
    """Background level and noise spread of data partly covered by anomalies.

    Sigma clipping: the median and 1.4826·MAD are recomputed on the values within
    ``n_clip`` spreads of the previous median until the kept set settles. Unlike a
    plain median and MAD, this converges on the anomaly-free background even when
    anomalies cover half a survey (their values form a long tail, the background a
    narrow peak); it fails only where anomalies leave no anomaly-free mode.

    Parameters
    ----------
    values : array_like
        Data or grid values; NaN are ignored.
    n_clip : float
        Clipping half-width in robust standard deviations.
    max_iter : int
        Most clipping passes.

    Returns
    -------
    (float, float)
        Background level and robust standard deviation (data units).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> v = np.concatenate([rng.normal(0.0, 1.0, 4000), rng.uniform(5, 200, 4000)])
    >>> round(float(np.median(v)), 1), [round(x, 1) for x in background_level(v)]
    (4.1, [-0.0, 1.0])
    """
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan")
    keep = v
    level = float(np.median(v))
    sigma = 1.4826 * float(np.median(np.abs(v - level)))
    for _ in range(max_iter):
        if not sigma > 0:
            break
        kept = v[np.abs(v - level) <= n_clip * sigma]
        if kept.size < 10 or kept.size == keep.size:
            break
        keep = kept
        level = float(np.median(keep))
        sigma = 1.4826 * float(np.median(np.abs(keep - level)))
    return level, sigma


def noise_level(values, order=2):
    """Instrument noise (standard deviation) from successive differences of a profile.

    Along-track readings a few centimetres apart see a smooth anomaly, so their
    ``order``-th differences are nearly pure noise, with variance ``C(2·order, order)``
    times the noise variance; their robust spread gives the noise even over dense
    anomalies.

    Parameters
    ----------
    values : array_like
        Readings in recorded order (NaN are skipped).
    order : int
        Difference order (2 removes a local slope).

    Returns
    -------
    float
        Noise standard deviation (data units).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> x = np.linspace(0, 10, 5000)
    >>> round(noise_level(100 * np.exp(-x**2) + rng.normal(0, 0.2, x.size)), 1)
    0.2
    """
    from math import comb

    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size <= order + 2:
        return float("nan")
    d = np.diff(v, n=order)
    scale = np.sqrt(comb(2 * order, order))
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / scale)


def merge_lobes(picks, *, pair_distance=PAIR_DISTANCE):
    """Merge the two lobes of dipolar (magnetic) anomalies into one pick each.

    Going from the strongest pick down, a weaker pick of the other sign within
    ``pair_distance`` of a stronger unpaired one is taken as its second lobe: the
    pair becomes one anomaly at their |value|-weighted centre (the source sits
    between the lobes, nearer the stronger), keeping the stronger lobe's value.

    Parameters
    ----------
    picks : pandas.DataFrame
        As :func:`pick` returns (``easting``, ``northing``, ``value``).
    pair_distance : float
        Largest lobe separation (m).

    Returns
    -------
    pandas.DataFrame
        The picks, pairs merged, strongest first, renumbered; ``n_lobes`` is 1 or 2,
        ``lobe_easting``/``lobe_northing`` hold the stronger lobe's position.

    Examples
    --------
    >>> import pandas as pd
    >>> p = pd.DataFrame({"easting": [0.0, 1.0, 5.0], "northing": [0.0, 0.0, 0.0],
    ...                   "value": [30.0, -10.0, 4.0], "row": [0, 0, 0], "col": [0, 10, 50]})
    >>> merge_lobes(p)[["easting", "value", "n_lobes"]].values.tolist()
    [[0.25, 30.0, 2.0], [5.0, 4.0, 1.0]]
    """
    p = picks.copy()
    p["lobe_easting"] = p["easting"]
    p["lobe_northing"] = p["northing"]
    p["n_lobes"] = 1
    if len(p) < 2:
        return p.reset_index(drop=True).assign(anomaly_id=np.arange(len(p)))
    order = np.argsort(-np.abs(p["value"].to_numpy()), kind="stable")
    p = p.iloc[order].reset_index(drop=True)
    e, n, v = (p[c].to_numpy(float) for c in ("easting", "northing", "value"))
    used = np.zeros(len(p), bool)
    drop = np.zeros(len(p), bool)
    for i in range(len(p)):
        if used[i] or drop[i]:
            continue
        candidates = [
            j
            for j in range(i + 1, len(p))
            if not (used[j] or drop[j])
            and np.sign(v[j]) == -np.sign(v[i])
            and np.hypot(e[j] - e[i], n[j] - n[i]) <= pair_distance
        ]
        if not candidates:
            continue
        j = min(candidates, key=lambda c: np.hypot(e[c] - e[i], n[c] - n[i]))
        w_i, w_j = abs(v[i]), abs(v[j])
        p.loc[i, "easting"] = (w_i * e[i] + w_j * e[j]) / (w_i + w_j)
        p.loc[i, "northing"] = (w_i * n[i] + w_j * n[j]) / (w_i + w_j)
        p.loc[i, "n_lobes"] = 2
        used[i] = True
        drop[j] = True
    p = p[~drop].reset_index(drop=True)
    p["anomaly_id"] = np.arange(len(p))
    return p


def pick(
    grid,
    *,
    threshold=None,
    min_separation=DEFAULT_SEPARATION,
    absolute=False,
    kind=None,
    noise=None,
    n_sigma=DEFAULT_N_SIGMA,
    pair_distance=PAIR_DISTANCE,
):
    """Pick anomaly peaks on a grid.

    A peak is a cell that is the largest within ``min_separation`` of it and
    exceeds ``threshold``.

    Parameters
    ----------
    grid : Grid
        The gridded channel.
    threshold : float, optional
        Minimum peak score (grid units, above the background level). Default:
        ``n_sigma`` times the noise (``noise`` if given, else the spread of
        :func:`background_level` of the grid) above the background level, which
        holds whether anomalies are sparse or cover most of the grid.
    min_separation : float
        Peaks closer than this (m) are merged into the larger one.
    absolute : bool
        Pick on |value − background| (magnetic anomalies have two signs).
    kind : {"emi", "mag"}, optional
        ``"mag"`` picks on |value − background| and merges the positive and
        negative lobes of one dipole (:func:`merge_lobes`); ``"emi"`` picks
        positive peaks.
    noise : float, optional
        Noise standard deviation of the data (grid units), e.g. from
        :func:`noise_level` of the raw readings.
    n_sigma : float
        Threshold in noise standard deviations when ``threshold`` is not given.
    pair_distance : float
        Lobe separation for ``kind="mag"`` (m).

    Returns
    -------
    pandas.DataFrame
        One row per anomaly, strongest first: ``anomaly_id``, ``easting``,
        ``northing`` (m), ``value`` (grid units, signed), ``row``, ``col``.

    Examples
    --------
    >>> from processing.anomalies import Grid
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
    if kind is not None and kind not in PICK_KINDS:
        raise SurveyError(f"unknown kind {kind!r}", fix=f"choose one of {', '.join(PICK_KINDS)}")
    absolute = absolute or kind == "mag"
    values = np.asarray(grid.values, float)
    level, spread = background_level(values)
    if not np.isfinite(level):
        level, spread = 0.0, 0.0
    score = np.abs(values - level) if absolute else values - level
    if threshold is None:
        sigma = spread if noise is None or not np.isfinite(noise) else max(float(noise), 0.0)
        threshold = n_sigma * sigma
    else:
        # an explicit threshold is on the value itself for signed picks
        threshold = float(threshold) - (0.0 if absolute else level)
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
    found = pd.DataFrame(
        {
            "anomaly_id": np.arange(len(rows)),
            "easting": grid.easting[cols] if len(cols) else np.array([], float),
            "northing": grid.northing[rows] if len(rows) else np.array([], float),
            "value": values[rows, cols] if len(rows) else np.array([], float),
            "row": rows,
            "col": cols,
        }
    )
    if kind == "mag":
        found = merge_lobes(found, pair_distance=pair_distance)
    return found
