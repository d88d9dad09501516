"""The whole job on one survey: correct, grid each channel, pick, fit, ready to export.

:func:`process_survey` is what ``cartgps process``, the report notebook and the
panels all run; it holds no science of its own, only the order of the steps, which
live in :mod:`processing.positioning` and :mod:`processing.anomalies`. Per channel:
:func:`processing.anomalies.levelled_readings`, ``grid_channel``, ``fit_anomalies`` (README,
"How process fits anomalies"), as the panels call them; then the coverage
(:mod:`processing.workflow._coverage_step`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import itemgetter

import numpy as np
import pandas as pd

from .._progress import as_progress
from .._validation import check_count, check_grid_area, check_process_options, emi_gates
from ..anomalies import (
    AnomalySettings,
    fit_anomalies,
    fits_table,
    grid_channel,
    level_groups,
    levelled_readings,
    refit_gates,
    survey_qc,
)
from ._coverage_step import coverage_inputs, run_coverage
from ._fit_lag import FIT_REFINEMENTS, fitted_channel, refine_lag_on_fits
from ._latency import correct_with_latency
from ._sensor_offsets import channel_positions
from ._targets import survey_targets

__all__ = ["ProcessResult", "process_survey"]

# process_survey's defaults for the settings it takes as arguments
_DEFAULTS = AnomalySettings()
# process_survey's arguments that describe the channels, and those the correction takes
_SENSOR_OPTIONS = (
    "emi_channel",
    "emi_height",
    "mag_channel",
    "mag_height",
    "field_inclination",
    "field_declination",
    "gate_times",
)
# the channels the correction's lag estimate may use: the first EMI gate and the magnetometer
_CHANNELS = itemgetter("emi_channel", "mag_channel")
_CORRECTION_OPTIONS = (
    "antenna_height",
    "antenna_offset",
    "lag",
    "lag_distance",
    "wheelbase",
    "track_width",
    "sensor_offsets",
)
# process_survey's arguments that are AnomalySettings fields
_TUNED = ("spacing", "fit_radius", "max_extra", "n_sigma", "residual_rounds", "sweeps")


@dataclass(eq=False)
class ProcessResult:
    """Everything :func:`process_survey` made.

    Attributes
    ----------
    survey : Survey
    correction : Correction
    grids : dict of str to Grid
        One grid per processed channel (background removed).
    anomalies : pandas.DataFrame
        One row per pick: ``kind`` (``emi``/``mag``), ``channel``, ``anomaly_id``,
        ``group_id`` (picks fitted together), ``easting``, ``northing`` (m), ``value``.
    fits : pandas.DataFrame
        One row per fitted dipole (see :func:`processing.anomalies.fits_table`).
    parameters : dict
        Every parameter used, for provenance; the latency as ``latency_s``,
        ``latency_interval_s``, ``latency_source`` (``"given"``, ``"estimated"``,
        ``"none"``) and ``latency_reason``; each channel's sensor offset as
        ``sensor_offsets`` (``{channel: {"forward": m, "left": m}}``) and
        ``sensor_heading_source``.
    qc : processing.anomalies.SurveyQC or None
        The field QC of the corrected survey (:func:`processing.anomalies.survey_qc`).
    coverage : processing.anomalies.Coverage or None
        The swept area, the boundary and the gaps (:func:`processing.anomalies.survey_coverage`).
    targets : pandas.DataFrame
        The dig list, one row per buried item in rank order
        (:func:`processing.anomalies.dig_list`); how it was made is in the correction's
        parameters (``diglist_*``, :func:`processing.workflow._targets.survey_targets`).
    """

    survey: object
    correction: object
    grids: dict = field(default_factory=dict)
    anomalies: pd.DataFrame = field(default_factory=pd.DataFrame)
    fits: pd.DataFrame = field(default_factory=pd.DataFrame)
    parameters: dict = field(default_factory=dict)
    qc: object = None
    coverage: object = None
    targets: pd.DataFrame = field(default_factory=pd.DataFrame)


def field_qc(survey, correction, sensors, settings=None, footprint=None):
    """The field QC of a run: :func:`processing.anomalies.survey_qc` on its channels.

    ``sensors`` holds :func:`process_survey`'s channel arguments (after :func:`_gated`):
    the EMI channel, or every time gate, in mV and the magnetic channel in nT have their
    noise measured as the run measures it. ``footprint`` (m) is the line-spacing threshold.
    """
    emi = sensors.get("emi_gates") or [sensors.get("emi_channel")]
    channels = {c: "mV" for c in emi if c is not None}
    if sensors.get("mag_channel") is not None:
        channels[sensors["mag_channel"]] = "nT"
    return survey_qc(survey, correction, channels=channels, footprint=footprint, settings=settings)


def _coverage_and_qc(survey, correction, sensors, swept, qc_settings, report):
    """The run's coverage and field QC (its footprint the line-spacing objective); then done."""
    cover = run_coverage(survey, correction, sensors, swept)
    qc = field_qc(survey, correction, sensors, qc_settings, cover.parameters["footprint_m"])
    report(1.0, "done")
    return cover, qc


def _run_parameters(correction, sensors, tuned, latency, used):
    """The run's parameters: method, channels, settings, latency and the position errors."""
    return {"method": correction.method, **sensors, **tuned, **latency, **_errors(used)}


def _fit_channels(survey, correction, sensors, settings, report, span=(0.2, 1.0), where=None):
    """Level, grid, pick and fit each channel: grids by channel, pick tables, fit rows, ...

    ``sensors`` holds :func:`process_survey`'s channel, height and field arguments; each
    channel is placed where its sensor was (``correction.parameters["sensor_offsets"]``).
    The fits count the position error the correction estimates it left, when it is above
    the settings' (``position_error_m``; :meth:`AnomalySettings.with_position_error`);
    the settings used are returned next, and last each channel's readings and fits
    (:func:`processing.workflow._fit_lag.fitted_channel`) for the lag refinement. The
    progress reported runs over ``span`` of ``report``'s; ``where`` holds the ``workers``
    and ``scheduler`` of :func:`processing.anomalies.fit_anomalies` (None: every core).
    """
    lo, hi = span
    settings = settings.with_position_error(correction.parameters.get("position_error_m"))
    given = (("emi", "emi_channel", "emi_height"), ("mag", "mag_channel", "mag_height"))
    channels = [(kind, sensors[c], sensors[h]) for kind, c, h in given if sensors[c] is not None]
    offsets = correction.parameters.get("sensor_offsets") or {}
    grids, picks, rows, evidence = {}, [], [], []
    for k, (kind, channel, height) in enumerate(channels):
        east, north = channel_positions(survey, correction, **offsets.get(channel, {}))
        clean, noise = levelled_readings(survey, east, north, channel, settings=settings)
        report(lo + (hi - lo) * k / len(channels), f"gridding {channel}")
        grid = grid_channel(east, north, clean, settings=settings, crs=survey.crs, channel=channel)
        grids[channel] = grid
        fitted = fit_anomalies(
            kind,
            channel,
            east,
            north,
            clean,
            noise,
            grid,
            height=height,
            line=level_groups(survey),
            running_level=survey.get("sensor") is not None,
            field_inclination=sensors["field_inclination"],
            field_declination=sensors["field_declination"],
            settings=settings,
            progress=lambda fraction, message, k=k: report(
                lo + (hi - lo) * (k + 0.5 + 0.5 * fraction) / len(channels), message
            ),
            **(where or {}),
        )
        picks.append(fitted.picks)
        gates = sensors.get("emi_gates") if kind == "emi" else None
        if gates:  # several time gates: the first's targets refitted on every gate
            rows.extend(
                refit_gates(
                    survey,
                    fitted,
                    east,
                    north,
                    gates=gates,
                    times=sensors["gate_times"],
                    height=height,
                    spacing=grid.spacing,
                    settings=settings,
                    line=level_groups(survey),
                )
            )
        else:
            rows.extend(fitted.rows)
        error = settings.position_error(kind)
        evidence.append(fitted_channel(channel, east, north, clean, fitted, height, error))
    return grids, picks, rows, settings, evidence


def _fit_and_refine(
    survey, correction, latency, sensors, settings, report, method, mast, estimated, where=None
):
    """The channels fitted, and an estimated lag refined on the fits (re-fitting if it moves).

    Returns the correction, its latency record and :func:`_fit_channels`' tuple; progress
    runs over 0.2-0.6 for the first fits and 0.6-1 for the re-fits when the lag is estimated;
    ``where``: the groups' ``workers`` and ``scheduler`` (:func:`_fit_channels`).
    """
    first = (0.2, 0.6) if estimated else (0.2, 1.0)
    fitted = _fit_channels(survey, correction, sensors, settings, report, first, where)
    if not estimated:
        return correction, latency, fitted
    edges = np.linspace(0.6, 1.0, FIT_REFINEMENTS + 1)
    spans = iter(zip(edges[:-1], edges[1:], strict=True))
    # the fitted dipoles place the anomalies far better than their peaks did
    return refine_lag_on_fits(
        survey,
        correction,
        latency,
        fitted,
        lambda c: _fit_channels(survey, c, sensors, settings, report, next(spans), where),
        method=method,
        channels=(sensors["emi_channel"], sensors["mag_channel"]),
        mast=mast,
    )


def _corrected(survey, method, sensors, mast, spacing, report):
    """The correction and its latency record (:func:`correct_with_latency`), the grid checked."""
    report(0.0, "correcting positions")
    correction, latency = correct_with_latency(survey, method, _CHANNELS(sensors), **mast)
    # the correction may straighten one noisy pass into a line: no grid then either
    check_grid_area(correction.easting, correction.northing, spacing, path=survey.source)
    return correction, latency


def _where(workers, scheduler):
    """Where the anomaly groups are fitted: ``workers`` checked (None: every core)."""
    counted = None if workers is None else check_count("workers", workers, 1)
    return {"workers": counted, "scheduler": scheduler}


def _errors(settings):
    """The position error (m per axis) the fits of each kind counted, as the parameters say it."""
    return {f"{k}_position_error": settings.position_error(k) for k in ("emi", "mag")}


def _gated(survey, sensors, *, spacing, method, mast):
    """The options checked; the sensor options with ``emi_channel`` the first gate, and the gates.

    One EMI channel: ``emi_gates`` None (a single-gate run, as before). Several time gates of
    one sensor, a range ``"Ch1..Ch4"`` or a list ``"Ch1,Ch2"``: the first is picked and
    gridded, every target fitted on every gate (:func:`processing.anomalies.refit_gates`);
    ``emi_gates`` and ``gate_times`` (µs; None given: ``EM61MK2_GATE_TIMES`` for gates numbered
    1 to 4) go into the run's parameters.
    """
    check_process_options(survey, **sensors, spacing=spacing, method=method, **mast)
    gates, times = emi_gates(sensors["emi_channel"], sensors["gate_times"], path=survey.source)
    several = len(gates) > 1
    return {
        **sensors,
        "emi_channel": gates[0] if gates else None,
        "emi_gates": list(gates) if several else None,
        "gate_times": list(times) if several else None,
    }


def process_survey(
    survey,
    *,
    emi_channel=None,
    emi_height=0.4,
    mag_channel=None,
    mag_height=0.3,
    field_inclination=None,
    field_declination=None,
    spacing=_DEFAULTS.spacing,
    method="auto",
    fit_radius=_DEFAULTS.fit_radius,
    max_extra=_DEFAULTS.max_extra,
    progress=None,
    n_sigma=_DEFAULTS.n_sigma,
    residual_rounds=_DEFAULTS.residual_rounds,
    sweeps=_DEFAULTS.sweeps,
    antenna_height=None,
    antenna_offset=None,
    lag=None,
    lag_distance=None,
    wheelbase=None,
    track_width=None,
    sensor_offsets=None,
    gate_times=None,
    qc_settings=None,
    footprint=None,
    boundary=None,
    min_gap_area=None,
    workers=None,
    scheduler=None,
):
    """Correct a survey, then level, grid, pick and fit each channel, and map its coverage.

    Parameters
    ----------
    survey : Survey
        As read by :func:`processing.read_survey`.
    emi_channel, mag_channel : str, optional
        EMI (mV; time gates ``"Ch1..Ch4"``, ``"Ch1,Ch2"``: :func:`_gated`), total-field (nT).
    emi_height, mag_height, field_inclination, field_declination : float
        Sensor heights above the ground (m); Earth's field (degrees), for a magnetic channel.
    method, antenna_height, antenna_offset, lag, lag_distance, wheelbase, track_width
        Correction, mast, latency, wheels (:func:`processing.correct`); no lag: estimated
        (:func:`processing.positioning.estimate_lag`), refined on the fits (``_fit_lag``).
    sensor_offsets, gate_times, qc_settings : dict, sequence of float, QCSettings, optional
        ``{channel: (forward, left)}``: a sensor's offset (m) from the ground point; gate times;
        the field-QC thresholds (:func:`field_qc`, ``ProcessResult.qc``; None: the defaults).
    spacing, fit_radius, max_extra, n_sigma, residual_rounds, sweeps
        The :class:`processing.anomalies.AnomalySettings` fields of those names.
    footprint, boundary, min_gap_area : float, path, float, optional
        Coverage: swath width (m; None: the instrument's), polygon file, smallest gap (m²).
    progress, workers, scheduler : None, bool or callable; int; str (``tcp://HOST:PORT``)
        None, True (a bar) or ``progress(fraction, message)``; groups fitted at once; Dask cluster.

    Returns
    -------
    ProcessResult

    Raises
    ------
    processing.errors.SurveyError
        Before any work: options the survey cannot take (``check_process_options``), bad settings.
    """
    report = as_progress(progress, desc="cartgps process")
    sensors = {k: v for k, v in locals().items() if k in _SENSOR_OPTIONS}  # as given, in order
    mast = {k: v for k, v in locals().items() if k in _CORRECTION_OPTIONS}
    sensors = _gated(survey, sensors, spacing=spacing, method=method, mast=mast)
    swept = coverage_inputs(survey, footprint, boundary, min_gap_area)
    where = _where(workers, scheduler)
    settings = AnomalySettings(**(tuned := {k: v for k, v in locals().items() if k in _TUNED}))
    correction, latency = _corrected(survey, method, sensors, mast, spacing, report)
    steps = (sensors, settings, report, method, mast, lag is None and lag_distance is None, where)
    correction, latency, fitted = _fit_and_refine(survey, correction, latency, *steps)
    grids, picks, rows, used, evidence = fitted
    cover, qc = _coverage_and_qc(survey, correction, sensors, swept, qc_settings, report)
    parameters = {**_run_parameters(correction, sensors, tuned, latency, used), **cover.parameters}
    picked = pd.concat(picks, ignore_index=True) if picks else pd.DataFrame()
    targets = survey_targets(survey, correction, evidence, fits := fits_table(rows), used, sensors)
    return ProcessResult(survey, correction, grids, picked, fits, parameters, qc, cover, targets)
