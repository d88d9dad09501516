"""The command line's field QC: ``--qc-settings FILE`` and the summary ``process`` prints.

A failed QC check never changes the exit status: the run did what was asked, and the QC
says how the survey measures up to its objectives (README, "Field QC").
"""

from __future__ import annotations

__all__ = ["add_qc_option", "qc_settings_from", "qc_summary"]


def add_qc_option(parser):
    """``--qc-settings FILE``: the QC thresholds (TOML), read before any work."""
    parser.add_argument(
        "--qc-settings",
        default=None,
        metavar="FILE",
        help="field-QC thresholds as a TOML file of 'key = value' lines (max_sample_spacing_m, "
        "max_share_over_spacing, max_speed_m_s, max_no_fix_share, max_position_error_m, "
        "max_hdop, max_receiver_sigma_m, pass_search_m, [max_noise] CHANNEL = value); "
        "default: the usual UXO objectives (README, Field QC)",
    )


def qc_settings_from(args):
    """The :class:`processing.anomalies.QCSettings` of ``--qc-settings`` (None: defaults)."""
    if getattr(args, "qc_settings", None) is None:
        return None
    from .anomalies import read_qc_settings

    return read_qc_settings(args.qc_settings)


def qc_summary(qc):
    """The QC lines to print: a one-line count, then one line per failed check.

    Parameters
    ----------
    qc : processing.anomalies.SurveyQC

    Returns
    -------
    summary : str
        ``QC: N pass, N fail, N not measured`` (for stdout).
    failures : list of str
        One line per failed check, value against threshold (for stderr).
    """
    counts = qc.table["status"].value_counts()
    parts = [f"{int(counts.get(s, 0))} {s}" for s in ("pass", "fail", "not measured")]
    return f"QC: {', '.join(parts)} (table in the GeoPackage's qc record)", qc.failure_lines()
