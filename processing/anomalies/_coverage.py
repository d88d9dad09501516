"""Coverage: the area the sensor swept, the survey boundary, and the gaps left in it.

The sensor sweeps a swath ``footprint`` metres wide across its track. The surveyed area is
the union of each pass's centre line buffered by ``footprint / 2`` with flat caps (the swath
ends where the readings end) and round joins (a turning sensor sweeps a round corner). A
pass never joins across a row without a fix, a change of line or sensor, or a step between
consecutive fixes longer than the footprint: the readings then leave a stretch of ground
that no footprint reached. The boundary is a given polygon, else the concave hull of the
swath (:func:`track_hull`). Gaps are the boundary less the covered area, one polygon each,
kept when larger than ``min_gap_area``; their width is the diameter of the largest circle
inside them (``shapely.maximum_inscribed_circle``).

The per-instrument footprints are :data:`FOOTPRINTS`, chosen by :func:`default_footprint`
(README, "Coverage"). Conventions (axes, units): ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .._validation import check_positive
from ..errors import ValueRangeError

__all__ = [
    "Coverage",
    "DEFAULT_FOOTPRINT",
    "FOOTPRINTS",
    "HULL_SPACINGS",
    "default_footprint",
    "gap_table",
    "swath",
    "survey_coverage",
    "track_hull",
]

#: Swath width across track (m) per instrument: ``{key: (metres, description)}``.
#: EM61 coils are 1 m by 0.5 m: a towed array (or an EM61 named as such) carries them
#: side by side, 0.5 m across track each; the single EM61-MK2 standard coil is towed with
#: its 1 m side across track. A frequency-domain conductivity meter sees about its coil
#: separation across (EM31 3.66 m; the EM38-MK2's widest pair 1 m). A magnetometer sensor's
#: footprint is the 0.5 m line spacing of UXO magnetometer surveys.
FOOTPRINTS = {
    "em61-mk2": (1.0, "EM61-MK2 standard coil (1 m across track)"),
    "em61-mk2-array": (0.5, "EM61-MK2 array coil (0.5 m across track)"),
    "em61": (0.5, "EM61 coil (0.5 m across track)"),
    "em31": (3.66, "EM31 (its 3.66 m coil separation)"),
    "em38-mk2": (1.0, "EM38-MK2 (its 1 m coil separation)"),
    "magnetometer": (0.5, "magnetometer sensor (the 0.5 m UXO line spacing)"),
}
#: Footprint (m) of a survey of no known instrument: the 0.5 m pass spacing of the report's
#: EM61 cart survey.
DEFAULT_FOOTPRINT = 0.5
#: The concave hull bridges a hole up to this many line spacings wide (:func:`track_hull`).
HULL_SPACINGS = 3.0
# readers whose format names the instrument
_FORMAT_INSTRUMENTS = {
    "geonics-r61": "em61-mk2",
    "geonics-r31": "em31",
    "geonics-n38": "em38-mk2",
    "magmap-stn": "magnetometer",
    "sensys-magdrone": "magnetometer",
    "magarrow": "magnetometer",
}


def default_footprint(survey):
    """The footprint of the survey's instrument (m), its source and the instrument.

    The reader's format names the instrument for Geonics dumps and magnetometer files; a
    table with EM61-MK2 gate columns ``Ch1``, ``Ch2``, ... (a DAT61MK2 export) is an
    EM61-MK2, an array coil when the survey has several sensors; a channel named ``EM61``
    is an EM61 coil. Anything else takes :data:`DEFAULT_FOOTPRINT`.

    Parameters
    ----------
    survey : Survey

    Returns
    -------
    footprint_m : float
        Swath width across track (m).
    source : str
        ``"instrument default"`` or ``"default"``.
    instrument : str or None
        The :data:`FOOTPRINTS` description, None for the default.

    Examples
    --------
    >>> import pandas as pd
    >>> from processing import Survey
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    >>> gates = pd.DataFrame({"Ch1": [1.0, 2.0], "Ch2": [0.5, 1.0]})
    >>> s = Survey(fx, table=gates, crs="EPSG:32616")
    >>> default_footprint(s)
    (1.0, 'instrument default', 'EM61-MK2 standard coil (1 m across track)')
    """
    key = _FORMAT_INSTRUMENTS.get(getattr(survey, "format", ""))
    names = {str(c).lower() for c in survey.table.columns}
    if key is None and {"ch1", "ch2"} <= names:
        key = "em61-mk2-array" if len(survey.sensors) > 1 else "em61-mk2"
    elif key is None and "em61" in names:
        key = "em61"
    if key is None:
        return DEFAULT_FOOTPRINT, "default", None
    metres, description = FOOTPRINTS[key]
    return metres, "instrument default", description


def _runs(easting, northing, labels, footprint):
    """Run number per row, -1 without a fix.

    A run breaks at a missing fix, a label change or a step longer than ``footprint``.
    """
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    ok = np.isfinite(east) & np.isfinite(north)
    new = np.ones(east.size, dtype=bool)
    if east.size > 1:
        step = np.hypot(np.diff(east), np.diff(north))
        with np.errstate(invalid="ignore"):
            joined = ok[1:] & ok[:-1] & (step <= footprint)
        for label in labels:
            values = pd.Series(np.asarray(label, dtype=object)).astype(str).to_numpy()
            joined &= values[1:] == values[:-1]
        new[1:] = ~joined
    run = np.cumsum(new) - 1
    return np.where(ok, run, -1)


def _pass_lines(easting, northing, labels, footprint):
    """The passes as LineStrings (runs of two or more distinct fixes) and the run numbers."""
    import shapely

    run = _runs(easting, northing, labels, footprint)
    keep = run >= 0
    coords = np.column_stack([easting, northing])[keep]
    ids = run[keep]
    if ids.size == 0:
        return [], run
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    ends = np.r_[starts[1:], ids.size]
    lines = []
    for a, b in zip(starts, ends, strict=True):
        part = coords[a:b]
        if b - a >= 2 and np.ptp(part, axis=0).max() > 0:
            lines.append(shapely.linestrings(part))
    return lines, run


def swath(easting, northing, *, footprint, labels=()):
    """The area a sensor ``footprint`` metres wide swept along its track (m²-valued polygon).

    Parameters
    ----------
    easting, northing : array_like
        The sensor's position per row (m), NaN where the row has no fix.
    footprint : float
        Swath width across track (m).
    labels : sequence of array_like
        Row labels a pass never crosses (line, sensor).

    Returns
    -------
    shapely.Geometry
        The union of each pass buffered by ``footprint / 2``, flat caps, round joins.

    Examples
    --------
    >>> along = np.arange(0.0, 10.01, 0.1)
    >>> east, north = np.r_[along, np.nan, along], np.r_[0 * along, 0.0, 0 * along + 1]
    >>> round(float(swath(east, north, footprint=0.5).area), 6)  # not joined across the NaN
    10.0
    >>> round(float(swath([0.0, 10.0], [0.0, 0.0], footprint=0.5).area), 6)  # a 10 m step
    0.0
    """
    import shapely

    footprint = check_positive("footprint", footprint, fix="pass e.g. footprint=0.5 (m)")
    lines, _ = _pass_lines(easting, northing, labels, footprint)
    if not lines:
        return shapely.Polygon()
    buffered = shapely.buffer(lines, footprint / 2, cap_style="flat", join_style="round")
    return shapely.union_all(buffered)


def _line_spacing(easting, northing, run):
    """Median distance (m) from a fix to the nearest fix of another pass, or None."""
    from scipy.spatial import cKDTree

    ok = run >= 0
    points, ids = np.column_stack([easting, northing])[ok], run[ok]
    if np.unique(ids).size < 2:
        return None
    tree = cKDTree(points)
    k = min(64, len(points))
    dist, index = tree.query(points, k=k)
    other = ids[index] != ids[:, None]
    found = other.any(axis=1)
    if not found.any():
        return None
    nearest = np.where(other, dist, np.inf).min(axis=1)[found]
    return float(np.median(nearest))


def _hull_ratio(points, max_edge):
    """The ``shapely.concave_hull`` ratio that removes border edges longer than ``max_edge``.

    GEOS's ratio is relative to the Delaunay edges of the points: the length threshold is
    ``min + ratio * (max - min)`` of their lengths.
    """
    import shapely

    edges = shapely.delaunay_triangles(shapely.multipoints(points), only_edges=True)
    lengths = shapely.length(shapely.get_parts(edges))
    lo, hi = float(lengths.min()), float(lengths.max())
    if hi <= lo:
        return 1.0
    return float(np.clip((max_edge - lo) / (hi - lo), 0.0, 1.0))


def track_hull(covered, spacing, footprint):
    """The survey boundary of a track: the concave hull of its swath.

    The hull is taken of the swath's outline (thinned to one vertex per ``footprint / 4``
    cell), so it follows the swath's outer edges and its flat ends. It removes border
    triangles whose edge exceeds :data:`HULL_SPACINGS` line spacings (at least twice the
    footprint): a missed pass leaves a hole ``2 * spacing - footprint`` wide, two missed
    passes ``3 * spacing - footprint``, which the hull bridges, so they stay inside the
    boundary as gaps; wider bays opening outwards are taken as outside the survey (give
    ``--boundary`` for those).

    Parameters
    ----------
    covered : shapely.Geometry
        The swath (:func:`swath`).
    spacing : float or None
        Line spacing (m); None (one pass) uses the footprint.
    footprint : float
        Swath width (m).

    Returns
    -------
    shapely.Polygon
        The boundary, or an empty polygon when nothing was covered.
    """
    import shapely

    if covered.is_empty:
        return shapely.Polygon()
    coords = shapely.get_coordinates(shapely.boundary(covered))
    cell = footprint / 4
    _, first = np.unique(np.floor(coords / cell).astype(np.int64), axis=0, return_index=True)
    points = coords[np.sort(first)]
    max_edge = max(HULL_SPACINGS * (spacing or footprint), 2.0 * footprint)
    hull = shapely.concave_hull(shapely.multipoints(points), ratio=_hull_ratio(points, max_edge))
    # the hull runs through outline vertices: add back any swath the thinning cut off
    return shapely.union_all([shapely.make_valid(hull), covered]).buffer(0)


@dataclass(eq=False)
class Coverage:
    """What :func:`survey_coverage` found.

    Attributes
    ----------
    covered : shapely.Geometry
        The swept area (projected CRS, m).
    boundary : shapely.Geometry
        The survey boundary.
    gaps : pandas.DataFrame
        One row per gap: ``gap_id``, ``area_m2`` (m²), ``width_m`` (diameter of the largest
        inscribed circle, m), ``easting``, ``northing`` (its centre, m) and ``geometry``
        (shapely polygon), largest first.
    fraction : float or None
        Covered area inside the boundary over the boundary's area.
    parameters : dict
        ``footprint_m``, ``min_gap_area_m2``, ``boundary_source``, ``line_spacing_m``,
        ``hull_max_edge_m``, ``covered_area_m2``, ``boundary_area_m2``,
        ``coverage_fraction``, ``coverage_gap_count``, ``coverage_gap_area_m2``.
    """

    covered: object
    boundary: object
    gaps: pd.DataFrame
    fraction: float | None
    parameters: dict = field(default_factory=dict)


def gap_table(boundary, covered, min_gap_area):
    """The polygons of ``boundary`` that ``covered`` leaves out, larger than ``min_gap_area``.

    Parameters
    ----------
    boundary, covered : shapely.Geometry
        The survey boundary and the swept area, in one projected CRS (m).
    min_gap_area : float
        Gaps of this area (m²) or smaller are dropped.

    Returns
    -------
    pandas.DataFrame
        :attr:`Coverage.gaps`' columns, largest first.

    Examples
    --------
    >>> import shapely
    >>> gaps = gap_table(shapely.box(0, 0, 10, 2), shapely.box(0, 0, 10, 1), 0.5)
    >>> len(gaps), float(gaps.area_m2[0]), float(gaps.width_m[0])
    (1, 10.0, 1.0)
    """
    import shapely

    columns = ["gap_id", "area_m2", "width_m", "easting", "northing", "geometry"]
    holes = shapely.get_parts(shapely.difference(boundary, covered))
    holes = [g for g in holes if g.geom_type == "Polygon" and g.area > min_gap_area]
    if not holes:
        return pd.DataFrame(
            {c: pd.Series(dtype=object if c == "geometry" else float) for c in columns}
        )
    holes.sort(key=lambda g: -g.area)
    radius = [
        shapely.maximum_inscribed_circle(g, tolerance=max(np.sqrt(g.area) * 1e-3, 1e-4))
        for g in holes
    ]
    centre = shapely.get_coordinates(shapely.get_point(radius, 0))
    return pd.DataFrame(
        {
            "gap_id": np.arange(len(holes), dtype=np.int64),
            "area_m2": [g.area for g in holes],
            "width_m": 2.0 * shapely.length(radius),
            "easting": centre[:, 0],
            "northing": centre[:, 1],
            "geometry": holes,
        }
    )


def survey_coverage(
    easting,
    northing,
    *,
    footprint,
    labels=(),
    boundary=None,
    boundary_source="concave hull of the track",
    min_gap_area=None,
    path=None,
):
    """The surveyed area, its fraction of the boundary, and the gaps.

    Parameters
    ----------
    easting, northing : array_like
        The sensor's position per row (m), NaN without a fix; a towed array's rows each at
        their own sensor.
    footprint : float
        Swath width across track (m).
    labels : sequence of array_like
        Row labels a pass never crosses (line, sensor).
    boundary : shapely.Geometry, optional
        The survey boundary in the same CRS; None: :func:`track_hull`.
    boundary_source : str
        What the boundary is, for the parameters.
    min_gap_area : float, optional
        Gaps of this area (m²) or smaller are dropped; None: ``footprint ** 2``.
    path : str or Path, optional
        The boundary's file, named when it does not overlap the survey.

    Returns
    -------
    Coverage

    Raises
    ------
    processing.errors.ValueRangeError
        A given boundary that does not overlap the swept area.

    Examples
    --------
    >>> import numpy as np
    >>> along = np.arange(0.0, 10.01, 0.05)
    >>> east = np.concatenate([along, along, along])
    >>> north = np.repeat([0.0, 0.5, 1.5], along.size)  # the pass at 1.0 m missing
    >>> line = np.repeat([1, 2, 4], along.size)
    >>> cov = survey_coverage(east, north, footprint=0.5, labels=[line])
    >>> len(cov.gaps), round(float(cov.gaps.area_m2[0]), 2), round(float(cov.gaps.width_m[0]), 2)
    (1, 5.0, 0.5)
    """
    import shapely

    footprint = check_positive("footprint", footprint, fix="pass e.g. footprint=0.5 (m)")
    if min_gap_area is None:
        min_gap_area = footprint**2
    min_gap_area = check_positive("min_gap_area", min_gap_area, fix="pass e.g. 0.25 (m²)")
    east, north = np.asarray(easting, float), np.asarray(northing, float)
    covered = swath(east, north, footprint=footprint, labels=labels)
    spacing = _line_spacing(east, north, _runs(east, north, labels, footprint))
    max_edge = None
    if boundary is None:
        boundary = track_hull(covered, spacing, footprint)
        max_edge = max(HULL_SPACINGS * (spacing or footprint), 2.0 * footprint)
    else:
        boundary = shapely.make_valid(boundary)
        if not shapely.intersects(boundary, covered):
            raise ValueRangeError(
                "the boundary does not overlap the surveyed area",
                path=path,
                fix="give the polygon of this survey's site, in any CRS it names",
            )
    inside = shapely.intersection(covered, boundary).area
    fraction = float(inside / boundary.area) if boundary.area > 0 else None
    gaps = gap_table(boundary, covered, min_gap_area)
    parameters = {
        "footprint_m": footprint,
        "min_gap_area_m2": min_gap_area,
        "boundary_source": boundary_source,
        "line_spacing_m": spacing,
        "hull_max_edge_m": max_edge,
        "covered_area_m2": float(covered.area),
        "boundary_area_m2": float(boundary.area),
        "coverage_fraction": fraction,
        "coverage_gap_count": len(gaps),
        "coverage_gap_area_m2": float(gaps["area_m2"].sum()) if len(gaps) else 0.0,
    }
    return Coverage(covered, boundary, gaps, fraction, parameters)
