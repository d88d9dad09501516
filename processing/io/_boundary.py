"""A survey boundary from a polygon file: ``cartgps process --boundary FILE``.

Any vector file GDAL reads (GeoPackage, GeoJSON, shapefile, KML, ...) through pyogrio; the
polygons of its first layer that holds any are merged and reprojected to the survey's CRS
with geopandas (pyproj).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FormatError

__all__ = ["read_boundary"]

_FIX = "give a GeoPackage, GeoJSON or shapefile whose layer holds the survey's boundary polygon"


def read_boundary(path, crs):
    """The survey boundary held in a polygon file, in ``crs``.

    Parameters
    ----------
    path : str or Path
        The polygon file; read only.
    crs : pyproj.CRS or str
        The survey's projected CRS.

    Returns
    -------
    shapely.Geometry
        A valid (multi)polygon in ``crs`` (m).

    Raises
    ------
    processing.errors.FormatError
        The file is missing or unreadable, holds no polygon, names no CRS, or its
        polygons cannot be placed in ``crs``.

    Examples
    --------
    >>> import tempfile, pathlib, geopandas, shapely
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "site.geojson"
    >>> square = shapely.box(500000, 4300000, 500010, 4300010)
    >>> geopandas.GeoDataFrame(geometry=[square], crs="EPSG:32616").to_file(out)
    >>> round(read_boundary(out, "EPSG:32616").area, 6)
    100.0
    """
    import geopandas
    import pyogrio
    import shapely

    path = Path(path)
    if not path.is_file():
        raise FormatError("no such boundary file", path=path, fix=_FIX)
    try:
        layers = pyogrio.list_layers(path)
    except Exception as exc:  # pyogrio raises its own DataSourceError
        raise FormatError(f"not a vector file GDAL reads ({exc})", path=path, fix=_FIX) from None
    found = []
    for name, kind in layers:
        if kind is not None and "polygon" not in str(kind).lower() and kind != "Unknown":
            continue
        try:
            frame = pyogrio.read_dataframe(path, layer=name)
        except Exception as exc:  # a layer GDAL lists but cannot read
            raise FormatError(f"layer {name} cannot be read ({exc})", path=path, fix=_FIX) from None
        if not isinstance(frame, geopandas.GeoDataFrame) or frame.geometry is None:
            continue
        geoms = frame.geometry.to_numpy()
        is_area = np.isin(shapely.get_type_id(geoms), (3, 6))  # Polygon, MultiPolygon
        if is_area.any():
            found.append((name, frame[is_area]))
            break
    if not found:
        kinds = ", ".join(f"{n}: {k}" for n, k in layers) or "no layers"
        raise FormatError(f"the boundary file holds no polygon ({kinds})", path=path, fix=_FIX)
    name, frame = found[0]
    if frame.crs is None:
        raise FormatError(
            f"the boundary layer {name} names no CRS",
            path=path,
            fix="save it with its CRS (a shapefile needs its .prj beside it)",
        )
    try:
        placed = frame.to_crs(crs)
    except Exception as exc:  # pyproj cannot transform between them
        raise FormatError(
            f"the boundary cannot be placed in the survey's CRS ({exc})", path=path, fix=_FIX
        ) from None
    polygon = shapely.make_valid(shapely.union_all(placed.geometry.to_numpy()))
    polygon = shapely.union_all([g for g in shapely.get_parts(polygon) if g.geom_type == "Polygon"])
    if polygon.is_empty or not np.isfinite(shapely.bounds(polygon)).all() or polygon.area <= 0:
        raise FormatError("the boundary's polygons are empty", path=path, fix=_FIX)
    return polygon
