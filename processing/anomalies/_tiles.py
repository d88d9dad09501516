"""Delaunay interpolation of many data in tiles: the grid of one triangulation, piece by piece.

A global Delaunay triangulation of a million cart readings costs seconds and a lot of
memory; the grid only needs, for each cell, the one triangle that contains it. A
triangle of the data within a tile (plus an overlap) is a triangle of the whole data's
triangulation exactly when its circumcircle holds no other datum (the empty-circle
property): certain when the circle lies inside the overlapped tile, and otherwise
checked against a k-d tree of all data. Cells whose triangle cannot be certified are
retried with a four times wider overlap, and the last few by one triangulation of all
the data. Where the triangulation is unique (no four data on one circle) the tiled
grid is therefore the untiled one, cell for cell; the convex hull of all data decides
which cells lie outside.

Conventions (axes, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np

from ..errors import SurveyError

__all__ = [
    "TILE_MIN_POINTS",
    "TILE_OVERLAP",
    "TILE_SIDE",
    "barycentric",
    "leaning",
    "tile_side",
    "triangulated",
]


#: Side (m) of the square tiles of ``tile="auto"``, the fastest in
#: ``benchmarks/bench_gridding.py`` where tiling paid at all.
TILE_SIDE = 50.0


#: From this many data on, ``tile="auto"`` tiles. None: never, as measured by
#: ``benchmarks/bench_gridding.py``: on cart surveys of 100k and 1M readings one
#: triangulation was as fast or faster (1M: 23 s against 100-270 s tiled), because
#: the slivers along a survey's straight outer passes have circumcircles hundreds of
#: metres wide that no tile certifies, and their cells fall back to the whole data.
TILE_MIN_POINTS = None


#: First overlap (m) of a tile: four cart passes, enough for nearly every cell.
TILE_OVERLAP = 2.0


def barycentric(triangles, cells, simplex):
    """Barycentric weights (n, 3) of ``cells`` (n, 2) in their triangles ``simplex`` (≥ 0)."""
    affine = triangles.transform[simplex]
    first = np.einsum("ijk,ik->ij", affine[:, :2], cells - affine[:, 2])
    return np.column_stack([first, 1.0 - first.sum(axis=1)])


def leaning(triangles, cells, simplex, weights=None):
    """Distance (m) each cell's interpolated value reaches: corner distances by weight.

    ``simplex`` is each cell's triangle, -1 outside (infinite there); see
    :func:`processing.anomalies.leaning_distance`.
    """
    inside = simplex >= 0
    out = np.full(len(cells), np.inf)
    s, c = simplex[inside], cells[inside]
    if weights is None:
        weights = barycentric(triangles, c, s)
    elif weights.shape[0] != s.size:
        weights = weights[inside]
    corners = triangles.points[triangles.simplices[s]]
    reach = np.linalg.norm(corners - c[:, None, :], axis=2)
    out[inside] = np.sum(np.clip(weights, 0.0, 1.0) * reach, axis=1)
    return out


def _fill(triangles, values, cells, simplex, method, max_distance):
    """Interpolated values of ``cells`` in their triangles (all ≥ 0); NaN where masked."""
    if method == "linear":
        weights = barycentric(triangles, cells, simplex)
        out = np.sum(weights * values[triangles.simplices[simplex]], axis=1)
    else:
        from scipy.interpolate import CloughTocher2DInterpolator

        weights = None
        out = CloughTocher2DInterpolator(triangles, values)(cells)
    if max_distance is not None:
        out[leaning(triangles, cells, simplex, weights) > max_distance] = np.nan
    return out


def _circumcircles(corners):
    """Centres (m, 2) and radii (m,) of triangles given as corners (m, 3, 2)."""
    a = corners[:, 0]
    b = corners[:, 1] - a
    c = corners[:, 2] - a
    d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    bb, cc = np.einsum("ij,ij->i", b, b), np.einsum("ij,ij->i", c, c)
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (c[:, 1] * bb - b[:, 1] * cc) / d
        uy = (b[:, 0] * cc - c[:, 0] * bb) / d
    return a + np.column_stack([ux, uy]), np.hypot(ux, uy)


def _certified(triangles, simplex, box, tree):
    """Which cells' local triangles are triangles of all the data (empty circumcircles)."""
    found = simplex >= 0
    ok = np.zeros(simplex.size, dtype=bool)
    if not found.any():
        return ok
    unique, inverse = np.unique(simplex[found], return_inverse=True)
    centre, radius = _circumcircles(triangles.points[triangles.simplices[unique]])
    west, east, south, north = box
    good = (
        (centre[:, 0] - radius >= west)
        & (centre[:, 0] + radius <= east)
        & (centre[:, 1] - radius >= south)
        & (centre[:, 1] + radius <= north)
    )
    check = np.flatnonzero(~good & np.isfinite(radius) & (radius < 4.0 * (east - west)))
    if check.size:
        # any datum strictly inside (its corners lie on the circle)
        inside = tree.query_ball_point(
            centre[check], radius[check] * (1.0 - 1e-9), return_length=True
        )
        good[check] = np.asarray(inside) == 0
    ok[found] = good[inverse]
    return ok


class _Buckets:
    """The data sorted into square buckets of one tile's side, for range look-ups."""

    def __init__(self, points, side):
        self.side = side
        self.key = np.floor(points / side).astype(np.int64)
        self.low = self.key.min(axis=0)
        self.key -= self.low
        self.rows = int(self.key[:, 1].max()) + 1
        flat = self.key[:, 0] * self.rows + self.key[:, 1]
        self.order = np.argsort(flat, kind="stable")
        self.sorted = flat[self.order]
        self.points = points

    def within(self, box):
        """Indices of the data inside ``box`` (west, east, south, north), edges included."""
        west, east, south, north = box
        lo = np.floor(np.array([west, south]) / self.side).astype(np.int64) - self.low
        hi = np.floor(np.array([east, north]) / self.side).astype(np.int64) - self.low
        columns = range(max(lo[0], 0), min(hi[0], int(self.key[:, 0].max())) + 1)
        y0, y1 = max(lo[1], 0), min(hi[1], self.rows - 1)
        if y0 > y1:
            return np.zeros(0, dtype=np.int64)
        parts = []
        for x in columns:
            start = np.searchsorted(self.sorted, x * self.rows + y0)
            stop = np.searchsorted(self.sorted, x * self.rows + y1, side="right")
            parts.append(self.order[start:stop])
        index = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
        p = self.points[index]
        keep = (p[:, 0] >= west) & (p[:, 0] <= east) & (p[:, 1] >= south) & (p[:, 1] <= north)
        return index[keep]


def tile_side(tile, points):
    """The tile side (m) :func:`triangulated` uses for ``tile`` on ``points``, or None.

    Raises
    ------
    SurveyError
        When ``tile`` is not "auto", None or a number > 0.
    """
    if tile is None:
        return None
    if isinstance(tile, str):
        if tile != "auto":
            raise SurveyError(
                f"tile must be 'auto', None or a side in metres, got {tile!r}",
                fix="pass tile='auto', tile=None or e.g. tile=25.0",
            )
        span = float(np.max(np.ptp(points, axis=0))) if len(points) else 0.0
        if TILE_MIN_POINTS is None or len(points) < TILE_MIN_POINTS or span <= 2 * TILE_SIDE:
            return None
        return TILE_SIDE
    if not (np.isscalar(tile) and np.isfinite(tile) and tile > 0):
        raise SurveyError(
            f"tile must be a side > 0 (m), 'auto' or None, got {tile!r}",
            fix="pass e.g. tile=25.0",
        )
    return float(tile)


def triangulated(points, values, cells, method, max_distance, *, tile="auto"):
    """Linear or Clough-Tocher interpolation at ``cells`` over the data's Delaunay triangles.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Data positions (m), relative to a local origin.
    values : ndarray, shape (n,)
    cells : ndarray, shape (m, 2)
        Where to interpolate (m), in the same coordinates.
    method : {"linear", "cubic"}
    max_distance : float or None
        Mask (NaN) cells farther than this (m) from every datum or leaning on data
        farther than this (:func:`leaning`).
    tile : "auto", float or None
        Side (m) of the tiles; "auto": :data:`TILE_SIDE` from :data:`TILE_MIN_POINTS`
        data on and when the data span more than two tiles; None: one triangulation.

    Returns
    -------
    ndarray, shape (m,)
        NaN outside the data's convex hull and where masked.
    """
    # scipy computes the barycentric transforms (find_simplex, LinearNDInterpolator) by one
    # LAPACK call per triangle; with OpenBLAS threads each tiny call synchronises them,
    # which took 42 s instead of 0.3 s for 200k triangles on a loaded two-core machine
    if len(points) < 10_000:  # a window's grid: the limit costs more than it saves
        return _triangulated(points, values, cells, method, max_distance, tile)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _triangulated(points, values, cells, method, max_distance, tile)


def _triangulated(points, values, cells, method, max_distance, tile):
    from scipy.spatial import ConvexHull, Delaunay, QhullError, cKDTree

    out = np.full(len(cells), np.nan)
    span = float(np.max(np.ptp(points, axis=0)))
    tile = tile_side(tile, points)
    tree = cKDTree(points) if max_distance is not None or tile is not None else None
    if max_distance is not None:
        dist, _ = tree.query(cells, distance_upper_bound=max_distance)
        pending = np.flatnonzero(np.isfinite(dist))
    else:
        pending = np.arange(len(cells))
    if tile is None:
        triangles = Delaunay(points)
        simplex = triangles.find_simplex(cells[pending])
        inside = simplex >= 0
        index = pending[inside]
        out[index] = _fill(triangles, values, cells[index], simplex[inside], method, max_distance)
        return out
    side = float(tile)
    # outside the convex hull of all data is outside every triangle: NaN
    hull = Delaunay(points[ConvexHull(points).vertices])
    pending = pending[hull.find_simplex(cells[pending]) >= 0]
    buckets = _Buckets(points, side)
    overlap = TILE_OVERLAP
    while pending.size:
        if overlap >= span:  # the last few: one triangulation of all the data
            rest = _triangulated(points, values, cells[pending], method, max_distance, None)
            out[pending] = rest
            break
        key = np.floor(cells[pending] / side).astype(np.int64)
        order = np.lexsort((key[:, 1], key[:, 0]))
        pending, key = pending[order], key[order]
        edges = np.flatnonzero(np.any(np.diff(key, axis=0) != 0, axis=1)) + 1
        unresolved = []
        for group, (kx, ky) in zip(
            np.split(pending, edges), key[np.concatenate([[0], edges])], strict=True
        ):
            box = (kx * side - overlap, (kx + 1) * side + overlap)
            box = (*box, ky * side - overlap, (ky + 1) * side + overlap)
            near = buckets.within(box)
            try:
                triangles = Delaunay(points[near])
            except (QhullError, ValueError):  # too few or collinear data in this tile
                unresolved.append(group)
                continue
            simplex = triangles.find_simplex(cells[group])
            ok = _certified(triangles, simplex, box, tree)
            done = group[ok]
            out[done] = _fill(
                triangles, values[near], cells[done], simplex[ok], method, max_distance
            )
            unresolved.append(group[~ok])
        pending = np.concatenate(unresolved) if unresolved else np.zeros(0, dtype=np.int64)
        overlap *= 4.0
    return out
