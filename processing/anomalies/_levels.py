"""Background levels: :func:`remove_level` and :func:`levelled_readings`, each channel's first step.

Readings in the instrument's unit (mV or nT, ``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ._targets import background_level, noise_level

__all__ = ["levelled_readings", "remove_level"]


def remove_level(values, *, line=None, min_per_line=50):
    """Subtract the anomaly-free background level, per line when lines are given.

    The level is :func:`processing.anomalies.background_level` (sigma-clipped
    median), so anomalies covering much of a line or survey do not lift it as they
    lift a plain median. Lines with fewer than ``min_per_line`` readings take the
    survey-wide level.

    Parameters
    ----------
    values : array_like
        Readings (mV or nT); NaN stay NaN.
    line : array_like, optional
        Line label per reading.
    min_per_line : int
        Fewest readings for a line of its own level.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> v = np.r_[np.full(60, 50000.0), 50000.0 + np.linspace(0, 300, 40)]
    >>> float(np.median(remove_level(v)[:60]))
    0.0
    """
    v = np.asarray(values, float)
    out = np.full(v.shape, np.nan)
    ok = np.isfinite(v)
    level, _ = background_level(v[ok])
    out[ok] = v[ok] - level
    if line is None:
        return out
    labels = np.asarray(line)
    for label in pd.unique(labels[ok]):
        member = ok & (labels == label)
        if member.sum() >= min_per_line:
            out[member] = v[member] - background_level(v[member])[0]
    return out


def levelled_readings(survey, easting, northing, channel):
    """A channel's readings with the survey-wide background level removed, and its noise.

    The first step of every channel in :func:`processing.workflow.process_survey`
    and in the gridding and dipole panels. The level is the sigma-clipped one of
    :func:`remove_level` over the whole survey; a level per line is only taken later,
    from the fits' residual (see :func:`processing.anomalies.fit_anomalies`), since
    over dense anomalies a line's raw readings hold too little background.

    Parameters
    ----------
    survey : Survey
        The survey.
    easting, northing : ndarray
        Corrected positions (m), one per row of the survey.
    channel : str
        Column of the readings (mV or nT).

    Returns
    -------
    clean : ndarray
        Readings minus the level (mV or nT), NaN where the reading or position is missing.
    noise : float
        Instrument noise standard deviation (mV or nT), from along-track second
        differences of the usable readings (:func:`processing.anomalies.noise_level`).
    """
    values = survey.readings(channel)
    ok = np.isfinite(easting) & np.isfinite(northing) & np.isfinite(values)
    clean = np.full(values.shape, np.nan)
    clean[ok] = remove_level(values[ok])
    return clean, noise_level(values[ok])
