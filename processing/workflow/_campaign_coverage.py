"""A campaign's coverage of its site: one boundary polygon over several surveys.

A campaign is several surveys of one site, each driven over part of it (one a day, one
per crew, one per instrument). Given the site's polygon (``cartgps process DIR --boundary
FILE``), the analyst asks two questions, and the campaign answers both:

* **Each survey**, in its own GeoPackage: the gaps inside the area it was driven over,
  its concave hull (as without a boundary), clipped to the site; the parts of the site
  the other surveys covered are no gap of this one (:func:`survey_site_coverage`).
* **The site**, in the campaign index: the polygon less the union of every survey's
  swept area (:func:`site_coverage`): the ``coverage_gaps`` layer of the index, the
  ground nobody covered, and the campaign's ``coverage_fraction``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ValueRangeError
from ._coverage_step import coverage_inputs, run_coverage

__all__ = ["SITE_SOURCE", "site_coverage", "survey_site_coverage"]

#: ``boundary_source`` of a campaign survey's coverage clipped to the site.
SITE_SOURCE = "concave hull of the track within the site boundary"
# the swept area sent back to the campaign: simplified to this share of the footprint
_SIMPLIFY = 0.05


def survey_site_coverage(survey, correction, sensors, options, site=None):
    """One campaign survey's coverage: its concave hull, clipped to the site's polygon.

    Parameters
    ----------
    survey, correction
        The survey and its correction.
    sensors : dict
        The run's ``emi_channel``/``mag_channel`` (whose sensor's positions sweep).
    options : dict
        ``footprint`` and ``min_gap_area`` as ``process_survey`` takes them (None: defaults).
    site : str or Path, optional
        The site's polygon file (:func:`processing.io.read_boundary`, in any CRS).

    Returns
    -------
    processing.anomalies.Coverage
        ``parameters`` name the site file as ``boundary_file`` and, with a site,
        ``boundary_source`` :data:`SITE_SOURCE`.

    Raises
    ------
    processing.errors.SurveyError
        A bad footprint, minimum gap or site file; a survey that lies outside the site.
    """
    import shapely

    footprint, min_gap = options.get("footprint"), options.get("min_gap_area")
    # the site read and checked against this survey's fixes, as process checks a boundary
    swept = coverage_inputs(survey, footprint, site, min_gap)
    own = run_coverage(survey, correction, sensors, {**swept, "boundary": None})
    if site is None:
        return own
    clipped = shapely.intersection(own.boundary, swept["boundary"])
    if clipped.is_empty or clipped.area <= 0 or not shapely.intersects(clipped, own.covered):
        raise ValueRangeError(
            "the survey's swept area lies outside the site boundary",
            path=site,
            fix="leave this survey out of the campaign, or give the polygon of its site",
        )
    cover = run_coverage(survey, correction, sensors, {**swept, "boundary": clipped})
    cover.parameters["boundary_source"] = SITE_SOURCE
    return cover


def swept_wkb(coverage):
    """The swept area as WKB, simplified well below the footprint: what a task sends back."""
    import shapely

    tolerance = _SIMPLIFY * coverage.parameters["footprint_m"]
    return shapely.to_wkb(shapely.simplify(coverage.covered, tolerance))


def site_coverage(site, swept, min_gap_area=None, footprints=()):
    """The site's gaps after every survey: its polygon less the union of the swept areas.

    Parameters
    ----------
    site : shapely.Geometry
        The site's polygon, in the surveys' CRS (m).
    swept : sequence of shapely.Geometry
        Each survey's swept area, same CRS.
    min_gap_area : float, optional
        Smallest gap kept (m²); None: the largest survey footprint squared (the
        coarsest sensor's: a gap it would not see is no gap of the campaign).
    footprints : sequence of float
        The surveys' footprints (m), for the default ``min_gap_area``.

    Returns
    -------
    gaps : pandas.DataFrame
        :func:`processing.anomalies.gap_table` of the site.
    parameters : dict
        ``site_area_m2``, ``site_covered_area_m2``, ``site_coverage_fraction``,
        ``site_gap_count``, ``site_gap_area_m2``, ``site_min_gap_area_m2``.

    Examples
    --------
    >>> import shapely
    >>> site = shapely.box(0, 0, 10, 4)
    >>> gaps, p = site_coverage(site, [shapely.box(0, 0, 10, 1), shapely.box(0, 2, 10, 4)], 0.5)
    >>> len(gaps), p["site_coverage_fraction"], float(gaps.area_m2[0])
    (1, 0.75, 10.0)
    """
    import shapely

    from ..anomalies import gap_table

    if min_gap_area is None:
        min_gap_area = max(footprints, default=0.5) ** 2
    covered = shapely.union_all(list(swept)) if len(swept) else shapely.Polygon()
    gaps = gap_table(site, covered, min_gap_area)
    inside = float(shapely.intersection(site, covered).area)
    return gaps, {
        "site_area_m2": float(site.area),
        "site_covered_area_m2": inside,
        "site_coverage_fraction": inside / site.area if site.area > 0 else None,
        "site_gap_count": len(gaps),
        "site_gap_area_m2": float(np.sum(gaps["area_m2"])) if len(gaps) else 0.0,
        "site_min_gap_area_m2": float(min_gap_area),
    }
