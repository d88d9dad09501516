"""The command line's coverage options: ``--footprint``, ``--boundary``, ``--min-gap-area``.

Kept beside :mod:`processing.cli` so that the command stays one readable module; the
defaults are :func:`processing.anomalies.default_footprint`'s and README's "Coverage".
"""

from __future__ import annotations

__all__ = ["add_coverage_options", "coverage_options", "coverage_text"]


def add_coverage_options(p):
    """--footprint M, --boundary FILE, --min-gap-area M2 (checked by process_survey)."""
    p.add_argument(
        "--footprint",
        type=float,
        default=None,
        metavar="M",
        help="the sensor's swath width across track (m); default per instrument: 0.5 an EM61 "
        "(array) coil, 1 an EM61-MK2 standard coil, 3.66 an EM31, 1 an EM38-MK2, 0.5 a "
        "magnetometer, else 0.5",
    )
    p.add_argument(
        "--boundary",
        default=None,
        metavar="FILE",
        help="the survey boundary: a polygon file (GeoPackage, GeoJSON, shapefile, any CRS); "
        "default: the concave hull of the swept track. For a campaign, the site's polygon: each "
        "survey's gaps within it, the site's gaps after every survey in the index",
    )
    p.add_argument(
        "--min-gap-area",
        type=float,
        default=None,
        metavar="M2",
        help="smallest coverage gap kept (m²; default the footprint squared)",
    )


def coverage_options(args):
    """The coverage options as :func:`processing.workflow.process_survey` takes them.

    For a campaign, ``boundary`` is the site's (:func:`processing.workflow.process_campaign`).
    """
    return {
        "footprint": args.footprint,
        "boundary": args.boundary,
        "min_gap_area": args.min_gap_area,
    }


def coverage_text(parameters):
    """One phrase for the command's summary: the coverage and the gaps."""
    fraction = parameters.get("coverage_fraction")
    if fraction is None:
        return "coverage not measured"
    return (
        f"{100 * fraction:.1f}% covered with a {parameters['footprint_m']:g} m footprint "
        f"({parameters['footprint_source']}), {parameters['coverage_gap_count']} gaps"
    )
