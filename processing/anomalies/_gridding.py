"""Gridding scattered survey data: :func:`grid` -> :class:`Grid`.

Interpolation is scipy's (:func:`scipy.interpolate.griddata`: Delaunay
triangulation, then linear, nearest or Clough-Tocher cubic). It is exact at
the data, fast for a million points, and makes no smoothing choice for the
analyst; verde's splines would smooth and cost far more for cart-sized data,
and the report itself interpolated the data to a grid before its fits.
Cells farther than ``max_distance`` from every datum are masked (NaN), and so are cells
whose interpolated value leans on data farther than that (:func:`leaning_distance`: the
slivers that close a concave outline): a grid never shows values where nothing was
measured.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import MAX_GRID_CELLS, check_grid_area
from ..errors import SurveyError
from ._settings import settings_or_default
from ._tiles import leaning, tile_side, triangulated

__all__ = ["GRID_METHODS", "DEFAULT_MAX_DISTANCE", "NODATA", "Grid", "grid", "grid_channel"]

#: Interpolation methods of :func:`grid` (those of :func:`scipy.interpolate.griddata`).
GRID_METHODS = ("linear", "nearest", "cubic")
#: Cells farther than this (m) from every datum are masked, unless told otherwise. Half a
#: metre covers the gap between cart passes 0.5 m apart and masks holes a metre across.
DEFAULT_MAX_DISTANCE = 0.5
#: The value written for masked cells in files (in memory they are NaN).
NODATA = -99999.0


@dataclass(eq=False)
class Grid:
    """A north-up grid of one channel.

    Attributes
    ----------
    values : numpy.ndarray
        Shape (n_northing, n_easting); row 0 is the northernmost row. NaN where masked.
    easting : numpy.ndarray
        Cell-centre eastings (m), ascending.
    northing : numpy.ndarray
        Cell-centre northings (m), descending (north-up).
    spacing : float
        Cell size (m), the same in both directions.
    crs : pyproj.CRS or None
        The CRS of the coordinates.
    channel : str
        Name of the gridded channel.
    nodata : float
        Value standing for masked cells in files.
    parameters : dict
        How the grid was made (method, max_distance, ...).
    """

    values: np.ndarray
    easting: np.ndarray
    northing: np.ndarray
    spacing: float
    crs: object = None
    channel: str = "values"
    nodata: float = NODATA
    parameters: dict = field(default_factory=dict)

    @property
    def shape(self):
        """(n_northing, n_easting)."""
        return self.values.shape

    @property
    def bounds(self):
        """(west, east, south, north) of the cell edges (m), verde's region order."""
        h = self.spacing / 2
        return (
            float(self.easting[0] - h),
            float(self.easting[-1] + h),
            float(self.northing[-1] - h),
            float(self.northing[0] + h),
        )

    @property
    def transform(self):
        """The affine transform (rasterio's ``from_origin``) of the north-up grid."""
        from affine import Affine

        west, _, _, north = self.bounds
        # written out: rasterio's from_origin multiplies Affines with `*`, which warns
        return Affine(self.spacing, 0.0, west, 0.0, -self.spacing, north)

    def sample(self, easting, northing):
        """Values at points, by bilinear interpolation (NaN outside or masked).

        Examples
        --------
        >>> g = Grid(np.array([[2.0, 3.0], [0.0, 1.0]]), np.array([0.0, 1.0]),
        ...          np.array([1.0, 0.0]), 1.0)
        >>> g.sample([0.5], [0.5]).tolist()
        [1.5]
        """
        from scipy.interpolate import RegularGridInterpolator

        interp = RegularGridInterpolator(
            (self.northing[::-1], self.easting),
            self.values[::-1],
            bounds_error=False,
            fill_value=np.nan,
        )
        pts = np.column_stack([np.ravel(northing), np.ravel(easting)])
        return interp(pts).reshape(np.shape(easting))


def leaning_distance(triangles, cells):
    """How far (m) each cell's interpolated value reaches for its data.

    The distance from the cell to each corner of its Delaunay triangle, weighted by that
    corner's share of the linear interpolation (its barycentric coordinate); infinite
    outside the triangulation. It is never below the distance to the nearest datum.
    Where the passes' ends leave the data's outline concave, the convex hull is closed
    by slivers metres long; a cell inside one sits millimetres from a datum yet takes
    half its value from a reading metres away, and the pickers read that as an anomaly.

    Parameters
    ----------
    triangles : scipy.spatial.Delaunay
        The data's triangulation.
    cells : ndarray, shape (n, 2)
        Cell centres, in the triangulation's coordinates (m).

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> from scipy.spatial import Delaunay
    >>> corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> cells = np.array([[0.0, 0.0], [0.25, 0.25], [2.0, 2.0]])
    >>> leaning_distance(Delaunay(corners), cells).round(3)  # a corner, inside, outside
    array([0.   , 0.572,   inf])
    """
    return leaning(triangles, cells, triangles.find_simplex(cells))


def grid(
    easting,
    northing,
    values,
    *,
    spacing,
    method="linear",
    max_distance=DEFAULT_MAX_DISTANCE,
    region=None,
    crs=None,
    channel="values",
    tile="auto",
):
    """Interpolate scattered data onto a regular north-up grid.

    Parameters
    ----------
    easting, northing : array_like
        Data positions (m); rows with NaN position or value are left out.
    values : array_like
        Data values (any unit).
    spacing : float
        Cell size (m).
    method : {"linear", "nearest", "cubic"}
        Interpolation (see :data:`GRID_METHODS`).
    max_distance : float or None
        Mask cells farther than this (m) from every datum, or (linear and cubic) whose
        value leans on data farther than this (:func:`leaning_distance`); None masks
        nothing beyond the data's convex hull.
    region : tuple, optional
        (west, east, south, north) of the cell centres (m); default the data bounds,
        snapped to whole multiples of ``spacing``.
    crs : pyproj.CRS, optional
        Carried to the :class:`Grid`.
    channel : str
        Name of the channel, carried to the :class:`Grid`.
    tile : "auto", float or None
        Linear and cubic: triangulate square tiles of this side (m) with overlap
        instead of all data at once (:func:`triangulated`; the same grid where the
        triangulation is unique); "auto" tiles where that measured faster
        (``processing.anomalies._tiles``; so far never), None never tiles. The side
        used is recorded in the grid's ``parameters["tile"]``.

    Returns
    -------
    Grid

    Examples
    --------
    >>> e, n = np.meshgrid(np.arange(0, 2.01, 0.1), np.arange(0, 1.01, 0.5))
    >>> g = grid(e.ravel(), n.ravel(), (2 * e + n).ravel(), spacing=0.5)
    >>> g.shape, g.values[0].round(6).tolist()  # north row first
    ((3, 5), [1.0, 2.0, 3.0, 4.0, 5.0])
    """
    from scipy.interpolate import griddata
    from scipy.spatial import cKDTree

    if method not in GRID_METHODS:
        raise SurveyError(
            f"unknown gridding method {method!r}", fix=f"choose one of {', '.join(GRID_METHODS)}"
        )
    if not (np.isscalar(spacing) and np.isfinite(spacing) and spacing > 0):
        raise SurveyError(
            f"grid spacing must be a number > 0 (m), got {spacing!r}", fix="pass e.g. --spacing 0.1"
        )
    e = np.asarray(easting, float).ravel()
    n = np.asarray(northing, float).ravel()
    v = np.asarray(values, float).ravel()
    ok = np.isfinite(e) & np.isfinite(n) & np.isfinite(v)
    if ok.sum() < 3:
        raise SurveyError(
            f"only {int(ok.sum())} data with a position and a value; gridding needs at least 3",
            fix="check the channel name and that the survey has fixes",
        )
    e, n, v = e[ok], n[ok], v[ok]
    if method != "nearest":
        # Delaunay needs triangles: points at one spot or on one line would crash Qhull
        check_grid_area(e, n, spacing)
    if region is None:
        west = np.floor(e.min() / spacing) * spacing
        east = np.ceil(e.max() / spacing) * spacing
        south = np.floor(n.min() / spacing) * spacing
        north = np.ceil(n.max() / spacing) * spacing
    else:
        west, east, south, north = (float(b) for b in region)
    ncol = int(round((east - west) / spacing)) + 1
    nrow = int(round((north - south) / spacing)) + 1
    if ncol * nrow > MAX_GRID_CELLS:
        raise SurveyError(
            f"a {spacing} m grid over this survey would have {ncol * nrow:,} cells",
            fix="choose a larger --spacing",
        )
    ge = west + spacing * np.arange(ncol)
    gn = north - spacing * np.arange(nrow)  # north-up
    mesh_e, mesh_n = np.meshgrid(ge, gn)
    # Interpolate relative to the grid origin: UTM-sized coordinates lose digits in Delaunay.
    points = np.column_stack([e - west, n - south])
    cells = np.column_stack([mesh_e.ravel() - west, mesh_n.ravel() - south])
    if method == "nearest":
        out = griddata(points, v, cells, method=method).reshape(mesh_e.shape)
        if max_distance is not None:
            dist, _ = cKDTree(points).query(cells, distance_upper_bound=max_distance)
            out[~np.isfinite(dist).reshape(out.shape)] = np.nan
        tile = None
    else:
        tile = tile_side(tile, points)
        out = triangulated(points, v, cells, method, max_distance, tile=tile).reshape(mesh_e.shape)
    return Grid(
        out,
        ge,
        gn,
        float(spacing),
        crs=crs,
        channel=channel,
        parameters={
            "method": method,
            "max_distance": max_distance,
            "spacing": float(spacing),
            "tile": tile,
        },
    )


def grid_channel(
    easting,
    northing,
    clean,
    *,
    settings=None,
    method="linear",
    max_distance=DEFAULT_MAX_DISTANCE,
    crs=None,
    channel="values",
):
    """Grid a channel's levelled readings as the pipeline does, at ``settings.spacing``.

    Parameters
    ----------
    easting, northing : ndarray
        Corrected positions (m).
    clean : ndarray
        Levelled readings from :func:`processing.anomalies.levelled_readings`; NaN rows
        are left out.
    settings : AnomalySettings, optional
        Its ``spacing`` is the cell size (m); None: the defaults.
    method : str
        Interpolation (:data:`GRID_METHODS`).
    max_distance : float or None
        Masking distance (m), as in :func:`grid`.
    crs : pyproj.CRS, optional
        Carried to the grid.
    channel : str
        Channel name, carried to the grid.

    Returns
    -------
    Grid
    """
    settings = settings_or_default(settings)
    ok = np.isfinite(easting) & np.isfinite(northing) & np.isfinite(clean)
    return grid(
        easting[ok],
        northing[ok],
        clean[ok],
        spacing=settings.spacing,
        method=method,
        max_distance=max_distance,
        crs=crs,
        channel=channel,
    )
