"""The coverage step of :func:`processing.workflow.process_survey`.

The options are checked, and a ``--boundary`` file read, before any work
(:func:`coverage_inputs`); once the track is corrected, :func:`run_coverage` sweeps the
footprint along each sensor's own positions (:func:`channel_positions`: a towed array's
rows sensor by sensor, a channel's sensor offset applied) with
:func:`processing.anomalies.survey_coverage`.
"""

from __future__ import annotations

from .._validation import check_positive
from ..anomalies import default_footprint, survey_coverage
from ..errors import ValueRangeError
from ..io import read_boundary
from ._sensor_offsets import channel_positions

__all__ = ["coverage_inputs", "run_coverage"]


def coverage_inputs(survey, footprint=None, boundary=None, min_gap_area=None):
    """The coverage options checked: footprint (given or the instrument's), boundary read.

    Parameters
    ----------
    survey : Survey
    footprint : float, optional
        Swath width across track (m); None: :func:`processing.anomalies.default_footprint`.
    boundary : str or Path, optional
        A polygon file (:func:`processing.io.read_boundary`); None: the track's concave hull.
    min_gap_area : float, optional
        Smallest gap kept (m²); None: ``footprint ** 2``.

    Returns
    -------
    dict
        ``footprint``, ``boundary`` (shapely geometry or None), ``min_gap_area`` and the
        parameters ``footprint_m``, ``footprint_source`` (``"given"``, ``"instrument
        default"``, ``"default"``), ``footprint_instrument``, ``boundary_file``.

    Raises
    ------
    processing.errors.SurveyError
        A footprint or minimum area that is not a positive number; a boundary file that
        cannot be read, holds no polygon, names no CRS or does not overlap the fixes.
    """
    if footprint is None:
        footprint, source, instrument = default_footprint(survey)
    else:
        footprint = check_positive("footprint", footprint, fix="pass e.g. --footprint 0.5 (m)")
        source, instrument = "given", None
    if min_gap_area is not None:
        min_gap_area = check_positive(
            "min_gap_area", min_gap_area, fix="pass e.g. --min-gap-area 0.25 (m²)"
        )
    polygon = None if boundary is None else read_boundary(boundary, survey.crs)
    if polygon is not None:  # refused before any work: the raw fixes must reach it
        _check_overlap(survey, polygon, footprint, boundary)
    return {
        "footprint": footprint,
        "boundary": polygon,
        "min_gap_area": min_gap_area,
        "parameters": {
            "footprint_m": footprint,
            "footprint_source": source,
            "footprint_instrument": instrument,
            "boundary_file": None if boundary is None else str(boundary),
        },
    }


def _check_overlap(survey, polygon, footprint, path):
    import numpy as np
    import shapely

    ok = survey.has_fix
    fixes = shapely.multipoints(np.column_stack([survey.easting[ok], survey.northing[ok]]))
    if not shapely.intersects(polygon, shapely.convex_hull(fixes).buffer(footprint)):
        west, south, east, north = shapely.bounds(polygon)
        raise ValueRangeError(
            f"the boundary (easting {west:.1f} to {east:.1f} m, northing {south:.1f} to "
            f"{north:.1f} m in the survey's CRS) does not overlap the survey's fixes",
            path=path,
            fix="give the polygon of this survey's site, in any CRS it names",
        )


def run_coverage(survey, correction, sensors, inputs):
    """The coverage of the corrected survey (:class:`processing.anomalies.Coverage`).

    The positions are those of the first channel processed (the EMI's, else the
    magnetometer's; the ground point without one), offset as the parameters record.
    ``inputs`` is :func:`coverage_inputs`' dict; the Coverage's parameters gain its
    ``footprint_source`` and ``boundary_file``.
    """
    offsets = correction.parameters.get("sensor_offsets") or {}
    channel = sensors.get("emi_channel") or sensors.get("mag_channel")
    east, north = channel_positions(survey, correction, **offsets.get(channel, {}))
    labels = [survey.get(role) for role in ("line", "sensor") if survey.get(role) is not None]
    given = inputs["boundary"] is not None
    coverage = survey_coverage(
        east,
        north,
        footprint=inputs["footprint"],
        labels=labels,
        boundary=inputs["boundary"],
        boundary_source="given" if given else "concave hull of the track",
        min_gap_area=inputs["min_gap_area"],
        path=inputs["parameters"]["boundary_file"],
    )
    coverage.parameters.update(inputs["parameters"])
    coverage.parameters["coverage_positions"] = channel or "ground point"
    return coverage
