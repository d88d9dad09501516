"""The lag refined on the fitted dipoles: :func:`process_survey`'s last latency step.

The herringbone of anomaly peaks (:mod:`processing.workflow._latency`) is quick and needs
no fit, but a peak is a poor mark of where a target lies: an inclined EMI target's or a
magnetic dipole's peak drifts along track across passes in a curve, and on surveys with
no latency at all that read as lags of ±0.03-0.07 s, some of them "significant". Once the
channels are fitted, the dipoles model whole anomalies, and the lag that best explains
their residuals (:func:`processing.positioning.estimate_lag_from_fits`) is far sharper.
So when ``process`` estimates the lag (none given) and the survey has time stamps, the
fits' residual lag is estimated; when it moves the lag by more than
:data:`FIT_TOLERANCE`, the positions are re-timed by the new total (or by none, when its
interval holds 0) and the channels fitted again, at most :data:`FIT_REFINEMENTS` times.
The sign of the lag: ``docs/conventions.md`` ("Time").
"""

from __future__ import annotations

import numpy as np

from ..positioning import FittedChannel, estimate_lag_from_fits
from ._latency import correct_with_latency

__all__ = ["FIT_REFINEMENTS", "FIT_TOLERANCE", "fitted_channel", "refine_lag_on_fits"]

#: Most re-fits the fits' lag may ask for. A first one takes the herringbone's error (up to
#: ±0.05 s on the held-out-like surveys) to a few ms; a second only matters when the
#: herringbone gave no lag and a large one is found.
FIT_REFINEMENTS = 2
#: A change of the lag (s) below this is not worth a re-fit: it moves a reading by under
#: 5 mm at cart speeds (≤ 1 m/s), within any fix's noise.
FIT_TOLERANCE = 0.005


def fitted_channel(name, easting, northing, clean, fitted, height, position_error):
    """A channel's readings and fits for the lag estimate.

    Parameters
    ----------
    name : str
    easting, northing : numpy.ndarray
        Where the channel's sensor was (m), as fitted.
    clean : numpy.ndarray
        Its levelled readings (:func:`processing.anomalies.levelled_readings`).
    fitted : processing.anomalies.AnomalyFits
        Its fits (the per-datum level they removed and each datum's error included).
    height : float
        Sensor height (m).
    position_error : float
        The position error (m per axis) the fits counted.

    Returns
    -------
    processing.positioning.FittedChannel
    """
    fits = tuple(fit for _, fit, _ in fitted.rows)
    data = np.asarray(clean, float) - fitted.level
    return FittedChannel(
        name,
        data,
        fitted.sd,
        float(height),
        fits,
        fitted.radius,
        easting,
        northing,
        float(position_error),
    )


def _applied_lag(record):
    """The lag (s) the record says was applied: 0 when none."""
    value = record.get("latency_s")
    return 0.0 if value is None else float(value)


def _herringbone(before):
    """The herringbone's lag (s), applied or not (None when it gave none)."""
    if "latency_herringbone_s" in before:
        return before["latency_herringbone_s"]
    if before.get("latency_s") is not None:
        return before["latency_s"]
    return before.get("latency_estimate_s")


def _unrefined(before, reason, refits):
    """The record when the fits give no estimate: why, beside the lag applied."""
    record = {**before, "latency_herringbone_s": _herringbone(before)}
    record.update(latency_fit_residual_s=None, latency_fit_groups=0)
    record.update(latency_fit_refinements=refits, latency_fit_reason=reason)
    return record


def _record(before, estimate, applied, total, refits):
    """The latency entries after the fits' estimate: source, value, interval, provenance."""
    record = dict(before)
    herringbone = _herringbone(before)
    low, high = applied + estimate.interval[0], applied + estimate.interval[1]
    record.update(
        latency_herringbone_s=herringbone,
        latency_fit_residual_s=float(estimate.lag),
        latency_fit_groups=int(estimate.n_anomalies),
        latency_fit_refinements=refits,
        latency_fit_reason=None,
        latency_method="dipole fits",
        latency_estimated_on="dipole fits",
        latency_interval_s=[float(low), float(high)],
        latency_channel=estimate.channel,
    )
    if low <= 0.0 <= high:
        record.update(
            latency_s=None,
            latency_estimate_s=float(total),
            latency_source="none",
            latency_reason=f"the lag estimated on the fitted dipoles, {total:.3f} s, is not "
            f"significant (its {estimate.confidence:.0%} interval {low:.3f} to {high:.3f} s "
            "holds 0)",
        )
    else:
        record.update(latency_s=float(total), latency_source="estimated", latency_reason=None)
        record.pop("latency_estimate_s", None)
    return record


def _kept(before, record, applied, total, estimate, refits):
    """The record when the lag stays as applied, the fits' estimate said beside it."""
    if not estimate.significant:
        low, high = estimate.interval
        reason = (
            f"the fits' residual lag, {estimate.lag:.3f} s, is not significant (interval "
            f"{low:.3f} to {high:.3f} s): the lag applied is kept"
        )
    elif abs(total - applied) >= FIT_TOLERANCE:
        reason = f"stopped after {refits} re-fits with {estimate.lag:.3f} s of lag left"
    else:
        reason = (
            f"the fits' residual lag, {estimate.lag:.3f} s, is under {FIT_TOLERANCE} s: "
            "the lag applied is kept"
        )
    said = ("latency_herringbone_s", "latency_fit_residual_s", "latency_fit_groups")
    fits = {k: record[k] for k in said}
    fits.update(latency_fit_refinements=refits, latency_fit_reason=reason)
    if refits == 0:
        # the applied lag (or none) is the herringbone's: its record stands
        return {**before, **fits}
    # the applied lag (or none) is the fits' of the last round
    record = {**record, **fits}
    if applied:
        # the interval is the last fits' (about ``total``); the lag kept is within the
        # tolerance of it, so the stated interval must hold the lag applied as well
        low, high = record["latency_interval_s"]
        record["latency_interval_s"] = [min(low, applied), max(high, applied)]
        record.update(latency_s=applied, latency_source="estimated", latency_reason=None)
        record.pop("latency_estimate_s", None)
    else:
        record.update(latency_s=None, latency_source="none", latency_estimate_s=float(total))
        record["latency_reason"] = (
            record.get("latency_reason") or f"on the fitted dipoles: {reason}"
        )
    return record


def refine_lag_on_fits(survey, correction, latency, fitted, refit, *, method, channels, mast):
    """Refine an estimated lag on the fitted dipoles, re-correcting and re-fitting as needed.

    Parameters
    ----------
    survey : Survey
    correction : Correction
        The survey corrected with the lag ``latency`` records (the herringbone's, or none).
    latency : dict
        Its ``latency_*`` and ``sensor_*`` entries (:func:`correct_with_latency`).
    fitted : tuple
        What ``refit(correction)`` returned for ``correction``; its last item is the
        list of :class:`~processing.positioning.FittedChannel`.
    refit : callable
        ``refit(correction)``: the channels fitted on a correction, as ``fitted``.
    method : str
        The correction method.
    channels : sequence of str
        The channels processed (for the sensor offsets).
    mast : dict
        :func:`correct_with_latency`'s other options (``lag`` and ``lag_distance`` None).

    Returns
    -------
    correction, latency, fitted
        As given when the fits' lag changes nothing (or there are no time stamps);
        else the survey corrected with the refined lag (``latency_source`` ``"estimated"``,
        ``latency_method`` ``"dipole fits"``, or ``"none"`` when its interval holds 0),
        its record (also ``latency_herringbone_s``, the first estimate;
        ``latency_fit_residual_s``, the lag the last fits still hold;
        ``latency_fit_refinements``; ``latency_fit_groups``; ``latency_fit_reason``, why
        the fits gave no estimate) and its fits.
    """
    time = survey.get("time")
    if time is None or not np.isfinite(np.asarray(time, float)).any():
        latency = _unrefined(latency, "no time stamps: the lag is in metres along track", 0)
        correction.parameters.update(latency)
        return correction, latency, fitted
    segment = survey.get("line")
    key = np.asarray(time, float)
    refits = 0
    while True:
        estimate = estimate_lag_from_fits(key, fitted[-1], segment=segment)
        if not estimate.estimated:
            latency = _unrefined(latency, estimate.reason, refits)
            break
        applied = _applied_lag(latency)
        total = applied + float(estimate.lag)
        record = _record(latency, estimate, applied, total, refits)
        target = _applied_lag(record)
        # only a change the fits are sure of moves the lag: an uncertain one keeps it
        if (
            not estimate.significant
            or abs(target - applied) < FIT_TOLERANCE
            or refits == FIT_REFINEMENTS
        ):
            latency = _kept(latency, record, applied, total, estimate, refits)
            break
        options = {**mast, "lag": target}
        correction, _ = correct_with_latency(survey, method, channels, **options)
        correction.parameters.update(record)
        refits += 1
        latency = {**record, "latency_fit_refinements": refits}
        for key_ in ("latency_rows_kept", "latency_rows_bridged", "latency_rows_extrapolated"):
            latency[key_] = correction.parameters.get(key_, 0)
        fitted = refit(correction)
    correction.parameters.update(latency)
    return correction, latency, fitted
