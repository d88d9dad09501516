"""GeoPackage writer and reader: the survey's hand-off to QGIS.

One GeoPackage per survey, with the layers :data:`processing.io.VECTOR_LAYERS` (``fixes``,
``track_raw``, ``track_corrected``, ``segments``, ``anomalies``, ``dipole_fits``, ``targets``)
and one float32 gridded-coverage raster ``grid_<channel>`` per gridded channel,
all in the survey CRS. Every vector layer gets a default QGIS style in the
``layer_styles`` table (QML templates in ``processing/io/styles``, made by QGIS
itself); rasters get a Cloud-Optimised GeoTIFF beside the GeoPackage with a
same-name ``.qml``, because QGIS styles rasters from sidecars only. A QGIS project named
after the file (table ``qgis_projects``, :func:`write_qgis_project`) holds every layer
styled, the grids with their colour ramps.

Every write builds the whole file under a temporary name in the output's folder
and moves it into place (:func:`processing.io.writing`), so an interrupted
export leaves any previous file intact and two runs cannot both take one output.
The processing parameters, the software version, the input file's SHA-256 and the
input-to-layer column mapping go in the table :data:`processing.io.PROVENANCE_TABLE`
(:func:`processing.io.write_provenance`), not in GDAL metadata, which GDAL would mirror into a
``.aux.xml`` beside the file. The file is GeoPackage 1.2, which GDAL 3.6 (Debian's
QGIS 3.22 LTR) reads fully.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import check_layer_columns
from .._version import VERSION
from ..errors import OutputError
from ._layers import (
    FIXES_COLUMNS,
    VECTOR_LAYERS,
    fixes_frame,
    points_layer,
    polygons_layer,
    segments_layer,
    track_layer,
    write_fixes,
    write_vector,
)
from ._output_checks import check_geopackage_path
from ._outputs import writing
from ._provenance import input_sha256, parameters_record, read_provenance, write_provenance
from ._qgis_project import write_qgis_project
from ._rasters import grid_table_name, write_cog, write_grid
from ._styles import write_styles

__all__ = [
    "GeoPackageContents",
    "read_geopackage",
    "write_geopackage",
]


def write_geopackage(
    path,
    survey,
    correction,
    grids=None,
    fits=None,
    *,
    anomalies=None,
    parameters=None,
    overwrite=False,
    cog=True,
    qc=None,
    coverage_gaps=None,
    targets=None,
):
    """Write a survey, its correction, grids and fits to one GeoPackage for QGIS.

    Parameters
    ----------
    path : str or Path
        Output ``.gpkg``. Never the input file; an existing file is replaced
        only with ``overwrite=True``.
    survey : Survey
        The survey as read.
    correction : Correction
        Its correction.
    grids : dict of str to Grid, or list of Grid, optional
        Gridded channels: one raster table ``grid_<channel>`` each (and a COG beside).
    fits : pandas.DataFrame, optional
        Dipole fits, one row per dipole with ``target_easting``/``target_northing``
        (see :func:`processing.anomalies.fits_table`): the ``dipole_fits`` layer.
    anomalies : pandas.DataFrame, optional
        Picked anomalies with ``easting``/``northing``: the ``anomalies`` layer.
    parameters : dict, optional
        Processing parameters to record as provenance (the correction's own, with
        its ``tilt_source``, and the survey's ``roles``, role -> input column, are
        always recorded).
    overwrite : bool
        Replace an existing output (and its grid sidecars).
    cog : bool
        Also write each grid as ``<stem>_<grid table>.tif`` with a ``.qml`` beside.
    qc : processing.anomalies.SurveyQC or dict, optional
        The field QC (:func:`processing.anomalies.survey_qc`), recorded as the metadata
        record ``qc`` (JSON, :meth:`~processing.anomalies.SurveyQC.record`) beside
        ``parameters``.
    coverage_gaps : pandas.DataFrame, optional
        The gaps in coverage (:attr:`processing.anomalies.Coverage.gaps`, a shapely
        ``geometry`` column): the ``coverage_gaps`` polygon layer, styled hatched.
    targets : pandas.DataFrame, optional
        The dig list (:func:`processing.anomalies.dig_list`, with ``easting_m``/``northing_m``):
        the ``targets`` layer, and ``<stem>_diglist.csv`` beside the GeoPackage, written and
        placed with it (all or nothing). None: an empty layer and no CSV.

    Returns
    -------
    Path
        The file written.

    Examples
    --------
    >>> import tempfile, pathlib, pandas as pd, pyogrio
    >>> from processing import Survey, correct
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    >>> s = Survey(fx, table=pd.DataFrame({"E": [0.0, 1.0], "N": [0.0, 0.0], "EM": [3, 4]}),
    ...            crs="EPSG:32616", roles={"easting": "E", "northing": "N"})
    >>> out = write_geopackage(pathlib.Path(tempfile.mkdtemp()) / "s.gpkg", s, correct(s, "raw"))
    >>> pyogrio.read_dataframe(out, layer="fixes").columns.tolist()[:7]
    ['fix_id', 'has_fix', 'easting_raw', 'northing_raw', 'easting', 'northing', 'motion_state']
    >>> [name for name, _ in pyogrio.list_layers(out)][:4]
    ['fixes', 'track_raw', 'track_corrected', 'segments']
    """
    check_layer_columns(
        survey, FIXES_COLUMNS
    )  # before any work: SQLite would refuse the layer at the end
    path = check_geopackage_path(path, survey, overwrite)
    grid_list = list(grids.values()) if isinstance(grids, dict) else list(grids or [])
    sidecars = [path.with_name(f"{path.stem}_{grid_table_name(g.channel)}.tif") for g in grid_list]
    diglist = [path.with_name(f"{path.stem}_diglist.csv")] if targets is not None else []
    for car in [*sidecars, *diglist]:
        if car.exists() and not overwrite:
            raise OutputError(
                f"a {'dig list' if car.suffix == '.csv' else 'grid GeoTIFF'} of this output "
                "exists already",
                path=car,
                fix="pass --overwrite to replace it",
            )
    frame, mapping = fixes_frame(survey, correction)
    crs = survey.crs.to_wkt()
    source = getattr(survey, "source", None)
    provenance = {
        "cartgps_version": VERSION,
        "parameters": json.dumps(parameters_record(survey, correction, parameters), default=str),
        "input_path": "" if source is None else str(source),
        "input_sha256": input_sha256(survey),
        "input_format": getattr(survey, "format", ""),
        "column_mapping": json.dumps(mapping),
        "crs": survey.crs.to_string(),
    }
    if qc is not None:
        provenance["qc"] = json.dumps(qc.record() if hasattr(qc, "record") else qc, default=str)
    vectors = {
        "track_raw": track_layer(survey, survey.easting, survey.northing, crs),
        "track_corrected": track_layer(survey, correction.easting, correction.northing, crs),
        "segments": segments_layer(survey, correction, crs),
        "anomalies": points_layer(anomalies, "easting", "northing", crs),
        "dipole_fits": points_layer(fits, "target_easting", "target_northing", crs),
        "targets": points_layer(targets, "easting_m", "northing_m", crs),
    }
    styled = VECTOR_LAYERS
    if coverage_gaps is not None:
        vectors["coverage_gaps"] = polygons_layer(coverage_gaps, crs)
        styled = (*VECTOR_LAYERS, "coverage_gaps")
    # the GeoPackage first: placing it claims the output against a concurrent run
    outputs = [path, *(p for car in sidecars if cog for p in (car, car.with_suffix(".qml")))]
    with writing([*outputs, *diglist], overwrite=overwrite) as (tmp, *tmp_sidecars):
        if diglist:  # a plain CSV a spreadsheet or a field tablet's GIS opens as points
            targets.to_csv(tmp_sidecars.pop(), index=False)
        write_fixes(tmp, frame, crs)
        for name in styled[1:]:
            write_vector(tmp, name, vectors[name])
        for g in grid_list:
            write_grid(tmp, g)
        write_styles(tmp, styled)
        write_provenance(tmp, provenance)
        write_qgis_project(
            tmp, path.name, survey.crs, name=path.stem, source=source, grids=grid_list
        )
        if cog:  # each COG's .qml goes beside it, under the partial name that follows it
            for g, car in zip(grid_list, tmp_sidecars[::2], strict=True):
                write_cog(car, g)
    return path


@dataclass(eq=False)
class GeoPackageContents:
    """What :func:`read_geopackage` gives back.

    Attributes
    ----------
    survey : Survey
        The survey rebuilt from the ``fixes`` layer (input columns under their
        input names, canonical columns, CRS, source path and format).
    correction : Correction
        Corrected positions, motion states and segments, method and parameters.
    grids : dict of str to Grid
        One per raster table, keyed by channel name.
    fits, anomalies : pandas.DataFrame
        The ``dipole_fits`` and ``anomalies`` layers without geometry.
    metadata : dict
        The provenance written (``parameters`` and, when written, ``qc`` decoded from JSON).
    """

    survey: object
    correction: object
    grids: dict
    fits: pd.DataFrame
    anomalies: pd.DataFrame
    metadata: dict


def read_geopackage(path):
    """Read back a GeoPackage written by :func:`write_geopackage`.

    Parameters
    ----------
    path : str or Path
        The GeoPackage.

    Returns
    -------
    GeoPackageContents

    Examples
    --------
    >>> import tempfile, pathlib, pandas as pd
    >>> from processing import Survey, correct
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    >>> s = Survey(fx, table=pd.DataFrame({"E": [0.0, 1.0], "N": [0.0, 0.0], "EM": [3, 4]}),
    ...            crs="EPSG:32616", roles={"easting": "E", "northing": "N"})
    >>> out = write_geopackage(pathlib.Path(tempfile.mkdtemp()) / "s.gpkg", s, correct(s, "lpf"))
    >>> back = read_geopackage(out)
    >>> back.survey.table.columns.tolist(), back.correction.method
    (['E', 'N', 'EM'], 'lpf')
    """
    import pyogrio
    import rasterio

    from ..anomalies import Grid
    from ..errors import FormatError
    from ..positioning import Correction
    from ..survey import Survey

    path = Path(path)
    if not path.is_file():
        raise FormatError("no such GeoPackage", path=path, fix="check the path")
    try:
        info = pyogrio.read_info(path, layer="fixes")
    except Exception as exc:  # pyogrio raises its own DataSourceError/DataLayerError
        raise FormatError(
            f"not a cartgps GeoPackage ({exc})", path=path, fix="export it with cartgps first"
        ) from None
    # GeoPackages of earlier cartgps versions kept it as GDAL dataset metadata
    meta = read_provenance(path) or dict(info.get("dataset_metadata") or {})
    mapping = json.loads(meta.get("column_mapping", "{}"))
    params = json.loads(meta.get("parameters", "{}"))
    meta["parameters"] = params
    if "qc" in meta:
        meta["qc"] = json.loads(meta["qc"])
    fixes = pyogrio.read_dataframe(path, layer="fixes", read_geometry=False)
    table = pd.DataFrame(index=fixes.index)
    for source_name, layer_name in mapping.items():
        table[source_name] = fixes[layer_name]
    # a nullable integer comes back as float with NaN: restore it where it was whole
    for col in table.columns:
        s = table[col]
        if pd.api.types.is_float_dtype(s) and s.isna().any():
            whole = s.dropna()
            if len(whole) and np.all(whole == np.round(whole)) and col not in mapping:
                table[col] = s.astype("Int64")
    crs = meta.get("crs") or info["crs"]
    roles = {}
    inverse = {v: k for k, v in mapping.items()}
    for role in ("easting", "northing"):
        if f"{role}_raw" in inverse:
            roles[role] = inverse[f"{role}_raw"]
    for role in ("latitude", "longitude"):
        if role in inverse and inverse[role] != role:
            roles[role] = inverse[role]
    canon = pd.DataFrame(
        {
            "easting": fixes["easting_raw"].to_numpy(float),
            "northing": fixes["northing_raw"].to_numpy(float),
            "has_fix": fixes["has_fix"].astype(bool).to_numpy(),
        }
    )
    survey = Survey(
        canon,
        table=table,
        crs=crs,
        roles=roles,
        source=meta.get("input_path") or None,
        format=meta.get("input_format") or "vector",
    )
    seg = fixes["segment_id"]
    correction = Correction(
        fixes["easting"].to_numpy(float),
        fixes["northing"].to_numpy(float),
        params.get("method", "unknown"),
        params,
        motion_state=None
        if fixes["motion_state"].isna().all()
        else fixes["motion_state"].astype(object).to_numpy(),
        segment_id=None if seg.isna().all() else seg.fillna(-1).astype(np.int64).to_numpy(),
    )
    layers = [name for name, _ in pyogrio.list_layers(path)]
    fits = (
        pyogrio.read_dataframe(path, layer="dipole_fits", read_geometry=False)
        if "dipole_fits" in layers
        else pd.DataFrame()
    )
    anomalies = (
        pyogrio.read_dataframe(path, layer="anomalies", read_geometry=False)
        if "anomalies" in layers
        else pd.DataFrame()
    )
    grids = {}
    import sqlite3

    with sqlite3.connect(path) as db:
        rasters = db.execute(
            "SELECT table_name, description FROM gpkg_contents "
            "WHERE data_type = '2d-gridded-coverage'"
        ).fetchall()
    for table_name, description in rasters:
        channel, _, param_text = (description or "").partition(": ")
        with rasterio.open(f"GPKG:{path}:{table_name}") as src:
            values = src.read(1).astype(float)
            nodata = src.nodata
            t = src.transform
            spacing = float(t.a)
            east = t.c + spacing * (np.arange(src.width) + 0.5)
            north = t.f - spacing * (np.arange(src.height) + 0.5)
        if nodata is not None:
            values[values == np.float32(nodata)] = np.nan
        grids[channel or table_name] = Grid(
            values,
            east,
            north,
            spacing,
            crs=crs,
            channel=channel or table_name,
            parameters=json.loads(param_text) if param_text else {},
        )
    return GeoPackageContents(survey, correction, grids, fits, anomalies, meta)
