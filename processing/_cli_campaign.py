"""The command line's campaign: ``cartgps process`` of several surveys (files, folders, globs).

Kept beside :mod:`processing.cli` so that the command stays one readable module. The
options are ``process``'s; one ``--boundary`` is the site's polygon: each survey's gaps
within it, and the site's gaps after every survey in the campaign index (README,
"Coverage and its gaps").
"""

from __future__ import annotations

import sys

from ._cli_inputs import columns_from
from ._cli_qc import qc_settings_from

__all__ = ["cmd_campaign", "site_text"]


def site_text(site):
    """One phrase on the site's coverage after every survey (empty without a boundary)."""
    if not site:
        return ""
    if "site_coverage_reason" in site:
        return f"; site coverage not measured ({site['site_coverage_reason']})"
    return (
        f"; site {100 * site['site_coverage_fraction']:.1f}% covered, "
        f"{site['site_gap_count']} gaps (the index's coverage_gaps)"
    )


def cmd_campaign(args, options, swept):
    """Process the surveys as a campaign; exit status 2 when any survey failed.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``cartgps process`` arguments.
    options : dict
        :func:`processing.workflow.process_survey`'s options of the arguments.
    swept : dict
        ``footprint``, ``boundary`` (the site's) and ``min_gap_area``.
    """
    from .workflow import process_campaign

    campaign = process_campaign(
        args.survey,
        args.out,
        scheduler=args.scheduler,
        overwrite=args.overwrite,
        crs=args.crs,
        columns=columns_from(args) or None,
        **options,
        **swept,
        qc_settings=qc_settings_from(args),  # a bad settings file stops it before any work
    )
    failed = campaign.summary[campaign.summary["error"] != ""]
    for row in failed.itertuples():
        print(f"cartgps process: error: {row.error}", file=sys.stderr)
    print(
        f"{len(campaign.summary) - len(failed)} of {len(campaign.summary)} surveys processed; "
        f"campaign index {campaign.index}{site_text(campaign.parameters['site_coverage'])}"
    )
    return 2 if len(failed) else 0
