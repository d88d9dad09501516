"""The grids of an export: one float32 gridded-coverage table each, and a COG beside the file.

A raster table is named by :func:`grid_table_name`; masked cells hold
:data:`processing.anomalies.NODATA`. QGIS styles rasters from sidecars only, so each
Cloud-Optimised GeoTIFF gets a same-name ``.qml`` (:func:`processing.io.rescaled_grid_qml`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._styles import rescaled_grid_qml

__all__ = [
    "grid_range",
    "grid_table_name",
    "write_cog",
    "write_grid",
]


def grid_table_name(channel):
    """The raster table of a channel: ``grid_`` + its name, lower case, safe characters.

    Examples
    --------
    >>> grid_table_name("EM61 ch1 (mV)")
    'grid_em61_ch1_mv'
    """
    import re

    safe = re.sub(r"[^0-9a-z]+", "_", str(channel).lower()).strip("_")
    return f"grid_{safe or 'values'}"


def _raster_profile(grid):
    """A grid as float32 with masked cells at NODATA, and the rasterio profile of it."""
    import rasterio

    from ..anomalies import NODATA

    values = np.where(np.isfinite(grid.values), grid.values, NODATA).astype(np.float32)
    crs = None if grid.crs is None else rasterio.crs.CRS.from_wkt(_wkt(grid.crs))
    profile = dict(
        width=values.shape[1],
        height=values.shape[0],
        count=1,
        dtype="float32",
        crs=crs,
        transform=grid.transform,
        nodata=NODATA,
    )
    return values, profile


def write_grid(path, grid):
    """Append one float32 gridded-coverage table, then record its nodata value."""
    import sqlite3

    import rasterio

    from ..anomalies import NODATA

    table = grid_table_name(grid.channel)
    values, profile = _raster_profile(grid)
    with rasterio.open(
        path,
        "w",
        driver="GPKG",
        **profile,
        RASTER_TABLE=table,
        RASTER_IDENTIFIER=table,
        RASTER_DESCRIPTION=f"{grid.channel}: {json.dumps(grid.parameters, default=str)}",
        APPEND_SUBDATASET="YES",
        TILE_FORMAT="TIFF",
    ) as dst:
        dst.write(values, 1)
    # rasterio does not save the nodata of a gridded coverage: record it ourselves
    with sqlite3.connect(path) as db:
        db.execute(
            "UPDATE gpkg_2d_gridded_coverage_ancillary SET data_null = ? "
            "WHERE tile_matrix_set_name = ?",
            (float(NODATA), table),
        )
    return table


def write_cog(path, grid):
    """A Cloud-Optimised GeoTIFF of the grid with a same-name QML beside it."""
    import rasterio

    values, profile = _raster_profile(grid)
    with rasterio.open(
        path,
        "w",
        driver="COG",
        **profile,
        COMPRESS="DEFLATE",
    ) as dst:
        dst.write(values, 1)
        dst.update_tags(channel=str(grid.channel))
    Path(path).with_suffix(".qml").write_text(rescaled_grid_qml(*grid_range(grid)), "utf-8")


def grid_range(grid):
    """The value range a grid's colour ramp spans: its 2nd to 98th percentile ((0, 1) if empty).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> grid_range(SimpleNamespace(values=np.array([[np.nan, 0.0], [50.0, 100.0]])))
    (2.0, 98.0)
    """
    finite = grid.values[np.isfinite(grid.values)]
    lo, hi = np.percentile(finite, [2, 98]) if finite.size else (0.0, 1.0)
    return float(lo), float(hi)


def _wkt(crs):
    import pyproj

    return pyproj.CRS.from_user_input(crs).to_wkt()
