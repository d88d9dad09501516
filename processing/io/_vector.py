"""GeoPackage and shapefile point layers (read with :mod:`pyogrio`), and the layer choice."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyproj

from ..crs import WGS84
from ..errors import FormatError
from ._columns import COORD_ROLES
from ._values import build_survey


def read_vector(path, crs, columns, layer=None, *, source=None):
    if isinstance(path, bytes):
        # bytes from a pipe: GDAL reads a GeoPackage from a named file only (without warnings)
        import tempfile

        with tempfile.TemporaryDirectory(prefix="cartgps-") as folder:
            copy = Path(folder) / "input.gpkg"
            copy.write_bytes(path)
            survey = read_vector(copy, crs, columns, layer, source=source)
        survey.source = source
        return survey
    import pyogrio
    import shapely

    where = source or path
    try:
        layers = pyogrio.list_layers(path)
    except Exception as exc:  # pyogrio raises its own DataSourceError family
        raise FormatError(
            f"the file cannot be opened as a GeoPackage or shapefile ({exc})",
            path=where,
            fix="check the file is a complete GeoPackage or shapefile",
        ) from None
    if len(layers) == 0:
        raise FormatError("the file holds no layer", path=where, fix="export a point layer")
    point_layers = [name for name, geom in layers if geom and "point" in str(geom).lower()]
    if not point_layers:
        kinds = ", ".join(f"{name} ({geom})" for name, geom in layers)
        raise FormatError(
            f"no point layer: the layers are {kinds}",
            path=where,
            fix="export the fixes as a point layer (one point per fix)",
        )
    layer = _choose_layer(where, point_layers, layer)
    meta, _, geometry, field_data = pyogrio.raw.read(path, layer=layer)
    table = pd.DataFrame(
        {name: values for name, values in zip(meta["fields"], field_data, strict=True)}
    )
    geoms = shapely.from_wkb(geometry) if geometry is not None else None
    n = len(table) if geoms is None else len(geoms)
    if geoms is None:
        raise FormatError("the layer has no geometry", path=where, fix="export a point layer")
    types = shapely.get_type_id(geoms)
    non_point = (types != 0) & (types != -1)
    if non_point.any():
        name = shapely.get_type_id(geoms[np.flatnonzero(non_point)[0]])
        kind = {1: "LineString", 2: "LinearRing", 3: "Polygon", 4: "MultiPoint"}.get(
            int(name), f"geometry type {int(name)}"
        )
        raise FormatError(
            f"layer '{layer}' holds {kind} geometries, not points",
            path=where,
            fix="export the fixes as a point layer (one point per fix)",
        )
    empty = shapely.is_missing(geoms) | shapely.is_empty(geoms)
    x = np.where(empty, np.nan, shapely.get_x(np.where(empty, None, geoms)))
    y = np.where(empty, np.nan, shapely.get_y(np.where(empty, None, geoms)))
    z = shapely.get_z(np.where(empty, None, geoms)) if shapely.has_z(geoms).any() else None
    layer_crs = pyproj.CRS.from_user_input(meta["crs"]) if meta.get("crs") else None
    if len(table) != n:
        table = pd.DataFrame(index=range(n))
    roles_in = dict(columns)
    for role in COORD_ROLES:
        roles_in.pop(role, None)
    geo = layer_crs is not None and layer_crs.is_geographic
    coord = pd.DataFrame({"__lon__": x, "__lat__": y} if geo else {"__east__": x, "__north__": y})
    work = pd.concat([coord, table], axis=1)
    if geo:
        roles_in.update(latitude="__lat__", longitude="__lon__")
        if layer_crs is not None and not layer_crs.equals(pyproj.CRS(WGS84)):
            to_wgs = pyproj.Transformer.from_crs(layer_crs, WGS84, always_xy=True)
            lon, lat = to_wgs.transform(x, y)
            work["__lon__"], work["__lat__"] = lon, lat
    else:
        roles_in.update(easting="__east__", northing="__north__")
    if z is not None and "elevation" not in roles_in:
        work["__z__"] = np.where(empty, np.nan, z)
        roles_in["elevation"] = "__z__"
    # the geometry supplies the coordinates: attribute columns named X/Lat/... are carried only
    survey = build_survey(
        where,
        work,
        crs,
        roles_in,
        lambda rows: [None for _ in rows],
        fmt="vector",
        parse=False,
        layer_crs=None if geo else layer_crs,
    )
    survey.table = survey.table.drop(
        columns=[
            c for c in ("__lon__", "__lat__", "__east__", "__north__", "__z__") if c in survey.table
        ]
    )
    survey.roles = {
        role: ("geometry" if name.startswith("__") else name) for role, name in survey.roles.items()
    }
    return survey


def _choose_layer(path, point_layers, layer):
    """The point layer to read: the one named, or the only one."""
    names = ", ".join(f"'{name}'" for name in point_layers)
    if layer is not None:
        if layer not in point_layers:
            raise FormatError(
                f"no point layer '{layer}'; the point layers are {names}",
                path=path,
                fix="name one of those layers with --layer NAME (layer= in Python)",
            )
        return layer
    if len(point_layers) > 1:
        raise FormatError(
            f"the file holds {len(point_layers)} point layers ({names}) and none was named",
            path=path,
            fix="choose one with --layer NAME (layer= in Python)",
        )
    return point_layers[0]
