"""Campaigns: many surveys processed as independent Dask tasks, and a campaign index.

:func:`process_campaign` runs :func:`processing.workflow.process_survey` (or only the
correction) on every survey, writes one GeoPackage per survey, then a campaign
index GeoPackage: one footprint polygon per survey with its summary figures. Given the
site's boundary polygon, each survey's gaps are those inside its own area and the site,
and the index holds the site's gaps after every survey
(:mod:`processing.workflow._campaign_coverage`).
"""

from __future__ import annotations

import glob
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import OutputError, SurveyError
from ..io import OutputLocationError, check_folder_writable, location_error, writing
from ._tasks import map_tasks

__all__ = ["SURVEY_SUFFIXES", "INDEX_NAME", "expand_surveys", "process_campaign"]

#: File endings taken from a folder given as a survey.
SURVEY_SUFFIXES = (".csv", ".txt", ".dat", ".xyz", ".nmea", ".r31", ".r61", ".gpkg", ".shp")
#: Name of the campaign index written beside the per-survey GeoPackages.
INDEX_NAME = "campaign_index.gpkg"
#: Footprint: the corrected track buffered by this much (m), so a pass covers its swath.
FOOTPRINT_BUFFER = 0.5


def expand_surveys(items):
    """Survey files from paths, folders and glob patterns, in a stable order.

    Parameters
    ----------
    items : sequence of str or Path
        Files, folders (their survey files, by :data:`SURVEY_SUFFIXES`) or glob patterns.

    Returns
    -------
    list of Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ("b.csv", "a.xyz", "notes.md"):
    ...     _ = (d / name).write_text("x")
    >>> [p.name for p in expand_surveys([d])]
    ['a.xyz', 'b.csv']
    """
    out = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            out.extend(sorted(p for p in path.iterdir() if p.suffix.lower() in SURVEY_SUFFIXES))
        elif any(ch in str(item) for ch in "*?["):
            matches = sorted(Path(p) for p in glob.glob(str(item)))
            if not matches:
                raise SurveyError(
                    f"the pattern {item} matches no file", fix="check the folder and the pattern"
                )
            out.extend(matches)
        else:
            out.append(path)
    seen, unique = set(), []
    for p in out:
        key = p.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(p)
    if not unique:
        raise SurveyError("no survey files found", fix="name survey files, a folder or a glob")
    stems = pd.Series([p.stem for p in unique])
    clash = stems[stems.duplicated()].tolist()
    if clash:
        raise SurveyError(
            f"several surveys share the name {clash[0]!r}, so their GeoPackages would collide",
            fix="rename them, or process them in separate runs",
        )
    return unique


@dataclass(frozen=True)
class SurveyTask:
    """One survey of a campaign: where it is, where its GeoPackage goes, how to process it."""

    source: str
    out: str
    options: tuple = ()
    reader: tuple = ()
    overwrite: bool = False
    site: str | None = None


def run_survey_task(task):
    """Read, process and export one survey; return its summary row (never raises for bad input).

    Bad input in one survey must not sink the campaign: its row carries the error
    message instead, and no GeoPackage is written for it.
    """
    from .._validation import check_layer_columns
    from ..io import FIXES_COLUMNS, read_survey, write_geopackage
    from ._campaign_coverage import survey_site_coverage, swept_wkb
    from ._pipeline import field_qc, process_survey

    options = dict(task.options)
    row = {"survey": task.source, "geopackage": "", "error": ""}
    try:
        survey = read_survey(task.source, **dict(task.reader))
        check_layer_columns(survey, FIXES_COLUMNS)  # before the work, not when writing it
        channels = options.get("emi_channel") or options.get("mag_channel")
        sensors = {}
        if channels:
            result = process_survey(survey, **options)
            correction, grids, fits = result.correction, result.grids, result.fits
            # the deliverables, as ``cartgps process`` writes them for one survey
            extra = dict(anomalies=result.anomalies, qc=result.qc, targets=result.targets)
            cover = result.coverage
            sensors = {k: result.parameters.get(k) for k in ("emi_channel", "mag_channel")}
        else:
            from ..positioning import correct

            keep = ("method", "antenna_height", "antenna_offset", "lag", "lag_distance")
            keep += ("wheelbase", "track_width")
            correction = correct(survey, **{k: v for k, v in options.items() if k in keep})
            grids, fits, cover = {}, None, None
        if cover is None or task.site is not None:  # the site's polygon clips its own hull
            cover = survey_site_coverage(survey, correction, sensors, options, task.site)
        if not channels:  # the positions' QC; the footprint the line spacing's objective
            qc = field_qc(
                survey, correction, {}, options.get("qc_settings"), cover.parameters["footprint_m"]
            )
            extra = {"qc": qc}
        record = {**options, "qc_settings": _settings_record(options.get("qc_settings"))}
        write_geopackage(
            task.out,
            survey,
            correction,
            grids,
            fits,
            overwrite=task.overwrite,
            parameters={"command": "process", **record, **cover.parameters},
            coverage_gaps=cover.gaps,
            **extra,
        )
    except OutputLocationError:
        raise  # a full or read-only disk stops every survey, not this one: stop the campaign
    except SurveyError as err:
        row["error"] = str(err)
        return row
    east, north = correction.easting, correction.northing
    ok = np.isfinite(east) & np.isfinite(north)
    step = np.hypot(np.diff(east[ok]), np.diff(north[ok]))
    shift = np.hypot(east - survey.easting, north - survey.northing)[ok]
    row.update(
        geopackage=str(task.out),
        crs=survey.crs.to_wkt(),
        n_rows=len(survey),
        n_fixes=survey.n_fixes,
        fix_fraction=survey.n_fixes / len(survey),
        method=correction.method,
        track_length_m=float(step.sum()),
        median_shift_m=float(np.median(shift)) if shift.size else np.nan,
        n_anomalies=len(extra.get("anomalies", ())),
        n_fits=0 if fits is None else len(fits),
        footprint=_footprint(east[ok], north[ok]),
        swept=swept_wkb(cover),
        footprint_m=cover.parameters["footprint_m"],
        coverage_fraction=cover.fraction,
        coverage_gap_count=len(cover.gaps),
        n_targets=len(extra.get("targets", ())),
        qc_failed=", ".join(extra["qc"].failed["check"]),
    )
    return row


def _settings_record(settings):
    """The QC settings as the parameters record them (their fields; None: the defaults)."""
    if settings is None:
        return None
    from dataclasses import asdict

    return asdict(settings)


def _footprint(east, north):
    """WKB of the buffered track (m), simplified: the survey's swath."""
    import shapely

    step = max(1, len(east) // 5000)  # a footprint needs no more than a few thousand vertices
    line = shapely.linestrings(np.column_stack([east[::step], north[::step]]))
    poly = shapely.buffer(line, FOOTPRINT_BUFFER, quad_segs=2)
    return shapely.to_wkb(shapely.simplify(poly, FOOTPRINT_BUFFER / 4))


@dataclass
class Campaign:
    """What :func:`process_campaign` made.

    Attributes
    ----------
    summary : pandas.DataFrame
        One row per survey (also the index layer's attributes).
    index : Path
        The campaign index GeoPackage.
    parameters : dict
        The options, the scheduler and ``site_coverage`` (the site's coverage figures,
        ``{}`` without a boundary).
    site_gaps : pandas.DataFrame or None
        The site's gaps after every survey (the index's ``coverage_gaps``), with a boundary.
    """

    summary: pd.DataFrame
    index: Path
    parameters: dict = field(default_factory=dict)
    site_gaps: pd.DataFrame | None = None


def process_campaign(
    surveys,
    out_dir,
    *,
    scheduler=None,
    progress=True,
    overwrite=False,
    crs=None,
    columns=None,
    boundary=None,
    **options,
):
    """Process many surveys as independent Dask tasks and write a campaign index.

    Parameters
    ----------
    surveys : sequence of str or Path
        Files, folders or glob patterns (:func:`expand_surveys`).
    out_dir : str or Path
        Folder for ``<survey stem>.gpkg`` per survey and :data:`INDEX_NAME`.
    scheduler : None, str or distributed.Client
        See :func:`processing.workflow.map_tasks`.
    progress : None, bool or callable
        ``True`` (the default): a ``tqdm.auto`` bar as surveys finish (``TQDM_DISABLE=1``
        silences it); ``None``/``False``: silent; a callable: ``progress(fraction,
        message)`` as surveys finish (``docs/conventions.md``, Progress).
    overwrite : bool
        Replace existing outputs.
    crs, columns
        Passed to :func:`processing.read_survey`.
    boundary : str or Path, optional
        The site's boundary, a polygon file in any CRS (:func:`processing.io.read_boundary`).
        Each survey's coverage gaps are those of its own concave hull within the site
        (:func:`~processing.workflow._campaign_coverage.survey_site_coverage`); the index
        gains the layer ``coverage_gaps``: the site less every survey's swept area, and
        the site's coverage in ``parameters`` (``site_coverage_fraction``, ...), when the
        surveys share one CRS (else ``site_coverage_reason`` says why not). A survey that
        lies outside the site is a failed survey, its row saying so.
    **options
        Passed to :func:`processing.workflow.process_survey` (channels, heights,
        field, spacing, method, antenna geometry, ``qc_settings``, ``footprint``,
        ``min_gap_area``). Without a channel only the positions are corrected (with
        their QC and coverage).

    Returns
    -------
    Campaign
    """
    import geopandas
    import shapely

    from ..io import GPKG_VERSION, write_provenance

    paths = expand_surveys(surveys)
    if boundary is not None:  # one bad site file is one message, before any work
        from ..io import read_boundary

        read_boundary(boundary, crs) if crs is not None else _check_file(boundary)
    out_dir = Path(out_dir)
    if out_dir.suffix.lower() == ".gpkg":
        raise OutputError(
            "several surveys need an output folder, not one GeoPackage",
            path=out_dir,
            fix="give --out a folder name",
        )
    index = out_dir / INDEX_NAME
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise (location_error(exc, index) or exc) from None
    if index.exists() and not overwrite:
        raise OutputError(
            "the campaign index exists already", path=index, fix="pass --overwrite to replace it"
        )
    check_folder_writable(index)  # before the work, not after it
    reader = tuple(sorted({"crs": crs, "columns": columns}.items(), key=lambda kv: kv[0]))
    tasks = [
        SurveyTask(
            str(p),
            str(out_dir / f"{p.stem}.gpkg"),
            tuple(sorted(options.items())),
            reader,
            overwrite,
            None if boundary is None else str(Path(boundary).resolve()),
        )
        for p in paths
    ]
    rows = map_tasks(run_survey_task, tasks, scheduler, progress, desc="campaign")
    summary = pd.DataFrame(rows)
    good = summary[summary["error"] == ""]
    crss = set(good["crs"]) if len(good) else set()
    target = None
    geoms = []
    if crss:
        import pyproj

        # one CRS for the index: the surveys' own when they share it, else WGS 84
        target = pyproj.CRS.from_wkt(next(iter(crss))) if len(crss) == 1 else pyproj.CRS(4326)
        for row in summary.itertuples():
            if row.error:
                geoms.append(None)
                continue
            geom = shapely.from_wkb(row.footprint)
            source = pyproj.CRS.from_wkt(row.crs)
            if not source.equals(target):
                move = pyproj.Transformer.from_crs(source, target, always_xy=True)
                geom = shapely.transform(
                    geom, lambda xy, m=move: np.column_stack(m.transform(*xy.T))
                )
            geoms.append(geom)
    else:
        geoms = [None] * len(summary)
    site_gaps, site = _site(boundary, summary, good, crss, target, options)
    table = summary.drop(columns=[c for c in ("footprint", "crs", "swept") if c in summary])
    layer = geopandas.GeoDataFrame(table, geometry=geoms, crs=target)
    import pyogrio

    from ..io import write_styles

    with writing([index], overwrite=overwrite) as (tmp,):
        pyogrio.write_dataframe(
            layer,
            tmp,
            layer="surveys",
            driver="GPKG",
            geometry_type="MultiPolygon",
            promote_to_multi=True,
            dataset_options={"VERSION": GPKG_VERSION},
        )
        if site_gaps is not None:  # the site's gaps after every survey, hatched in QGIS
            attributes = site_gaps.drop(columns="geometry")
            gaps = geopandas.GeoDataFrame(attributes, geometry=list(site_gaps.geometry), crs=target)
            pyogrio.write_dataframe(
                gaps, tmp, layer="coverage_gaps", driver="GPKG", geometry_type="Polygon"
            )
            write_styles(tmp, ["coverage_gaps"])
        # a table of its own, not GDAL metadata: GDAL would mirror that into a .aux.xml
        write_provenance(
            tmp,
            {
                "parameters": json.dumps(
                    {**options, "boundary": None if boundary is None else str(boundary)},
                    default=str,
                ),
                "surveys": json.dumps([str(p) for p in paths]),
                "site_coverage": json.dumps(site),
            },
        )
    parameters = {"options": options, "scheduler": str(scheduler), "site_coverage": site}
    return Campaign(table, index, parameters, site_gaps)


def _check_file(boundary):
    from ..errors import FormatError

    if not Path(boundary).is_file():
        raise FormatError(
            "no such boundary file", path=boundary, fix="give the site's polygon file"
        )


def _site(boundary, summary, good, crss, target, options):
    """The site's gaps and coverage after every survey (None, {} without a boundary)."""
    import shapely

    from ..io import read_boundary
    from ._campaign_coverage import site_coverage

    if boundary is None:
        return None, {}
    if len(crss) != 1:
        why = "no survey was processed" if not crss else "the surveys are in different CRSs"
        return None, {"site_coverage_reason": why}
    polygon = read_boundary(boundary, target)
    swept = [shapely.from_wkb(w) for w in good["swept"]]
    gaps, site = site_coverage(
        polygon, swept, options.get("min_gap_area"), list(good["footprint_m"])
    )
    return gaps, {"boundary_file": str(boundary), **site}
