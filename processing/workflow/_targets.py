"""A run's dig list: its fits, the readings they were fitted to, and the correction's error model.

:func:`survey_targets` is :func:`process_survey`'s last step: it states the position error the
correction left as a :class:`processing.anomalies.PositionErrorModel`, gives each reading its
velocity (what a lag error moves it by) and calls :func:`processing.anomalies.dig_list`.
"""

from __future__ import annotations

import numpy as np

from ..anomalies import MATCH_FLOOR, MATCH_MAX, TOI_RATIO, PositionErrorModel, dig_list
from ..positioning import GAP_FACTOR

__all__ = ["reading_velocity", "survey_targets"]


def reading_velocity(key, easting, northing, line=None, gap_factor=GAP_FACTOR):
    """Each reading's d(position)/d(key): m/s for times, a unit tangent for distances.

    Runs break where the key's step exceeds ``gap_factor`` median steps or the line changes;
    NaN where a run has fewer than three readings or the key does not increase.

    Examples
    --------
    >>> t = np.arange(5.0)
    >>> reading_velocity(t, 0.5 * t, np.zeros(5))[:, 0].tolist()
    [0.5, 0.5, 0.5, 0.5, 0.5]
    """
    key = np.asarray(key, float)
    out = np.full((key.size, 2), np.nan)
    rows = np.flatnonzero(np.isfinite(key) & np.isfinite(easting) & np.isfinite(northing))
    if rows.size < 3:
        return out
    rows = rows[np.argsort(key[rows], kind="stable")]
    step = np.diff(key[rows])
    positive = step[step > 0]
    limit = gap_factor * (np.median(positive) if positive.size else 0.0)
    cut = step > limit
    if line is not None:
        labels = np.asarray(line)[rows]
        cut |= labels[1:] != labels[:-1]
    for run in np.split(rows, np.flatnonzero(cut) + 1):
        k = key[run]
        if run.size >= 3 and np.all(np.diff(k) > 0):
            out[run, 0] = np.gradient(easting[run], k)
            out[run, 1] = np.gradient(northing[run], k)
    return out


def _distance_along(easting, northing):
    """Distance (m) along the readings in recorded order (NaN rows skipped)."""
    ok = np.isfinite(easting) & np.isfinite(northing)
    out = np.full(easting.size, np.nan)
    e, n = easting[ok], northing[ok]
    out[ok] = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(e), np.diff(n)))])
    return out


def survey_targets(survey, correction, channels, fits, settings, sensors):
    """The dig list of a run; how it was made goes into ``correction.parameters``.

    Parameters
    ----------
    survey : Survey
    correction : Correction
        The correction the fits used (its ``position_error_m`` and lag record).
    channels : list of processing.positioning.FittedChannel
        Each channel's readings and fits, as fitted.
    fits : pandas.DataFrame
        The run's fits table (with ``fit_id``).
    settings : AnomalySettings
        The settings the fits used (their position error is the model's fallback).
    sensors : dict
        :func:`process_survey`'s sensor options (``emi_height``, ``mag_height``, m).

    Returns
    -------
    pandas.DataFrame
        :func:`processing.anomalies.dig_list`'s table. ``correction.parameters`` gains
        ``diglist_error_model`` (the model's fields), ``diglist_error_model_source``,
        ``diglist_match_floor_m``, ``diglist_match_max_m``, ``diglist_toi_ratio``,
        ``diglist_radius_level``, ``diglist_low_confidence_below`` (the signal-to-misfit
        ratio under which a one-channel row is ``low confidence``) and the counts
        ``diglist_listed``, ``diglist_low_confidence``.
    """
    fallback = max(settings.position_error("emi"), settings.position_error("mag"))
    model = PositionErrorModel.from_correction(correction.parameters, fallback=fallback)
    time = survey.get("time")
    line = survey.get("line")
    velocity = {}
    for channel in channels:
        if model.lag_unit == "s" and time is not None:
            key = np.asarray(time, float)
        else:
            key = _distance_along(channel.easting, channel.northing)
        velocity[channel.name] = reading_velocity(key, channel.easting, channel.northing, line)
    table = dig_list(
        fits,
        channels,
        model=model,
        velocity=velocity,
        crs=survey.crs,
        heights={"emi": sensors["emi_height"], "mag": sensors["mag_height"]},
        settings=settings,
    )
    correction.parameters.update(
        diglist_error_model=model.parameters(),
        diglist_error_model_source=model.source,
        diglist_match_floor_m=MATCH_FLOOR,
        diglist_match_max_m=MATCH_MAX,
        diglist_toi_ratio=TOI_RATIO,
        diglist_radius_level=0.95,
        diglist_low_confidence_below=settings.n_sigma,
        diglist_listed=int((table["status"] == "listed").sum()),
        diglist_low_confidence=int((table["status"] != "listed").sum()),
    )
    return table
