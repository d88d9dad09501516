"""Background levels: :func:`remove_level` and :func:`levelled_readings`, each channel's first step.

Readings in the instrument's unit (mV or nT), lengths in metres (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ._settings import settings_or_default
from ._targets import background_level, noise_level

__all__ = ["level_groups", "level_window", "levelled_readings", "remove_level", "running_level"]


def level_groups(survey):
    """One label per row for the background level: the line, and the sensor of an array.

    Each sensor of a towed array has a level of its own (their coils drift apart), so
    a line's readings are levelled per sensor. None when the survey has neither role.

    Examples
    --------
    >>> import pandas as pd
    >>> from processing import Survey
    >>> fx = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True,
    ...                    "line": ["a", "a"], "sensor": ["1", "2"]})
    >>> level_groups(Survey(fx, table=fx[["easting"]], crs="EPSG:32616")).tolist()
    ['a|1', 'a|2']
    """
    parts = [survey.get(role) for role in ("line", "sensor")]
    parts = [np.asarray(p).astype(str) for p in parts if p is not None]
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]
    return np.char.add(np.char.add(parts[0], "|"), parts[1])


def level_window(easting, northing, length, groups=None):
    """Readings (odd, ≥ 5) spanning ``length`` m along track at the median step.

    The step is the median distance between successive readings of a group (m),
    over readings with positions; None when no step can be measured.

    Examples
    --------
    >>> level_window(np.arange(0.0, 50.0, 0.1), np.zeros(500), 15.0)
    151
    """
    e, n = np.asarray(easting, float), np.asarray(northing, float)
    step = np.hypot(np.diff(e), np.diff(n))
    if groups is not None:
        labels = np.asarray(groups)
        step = step[labels[1:] == labels[:-1]]
    step = step[np.isfinite(step) & (step > 0)]
    if step.size == 0:
        return None
    count = int(round(float(length) / float(np.median(step))))
    return max(5, count | 1)


def running_level(values, window, n_clip=3.0, rounds=3):
    """Sigma-clipped running median of a profile in recorded order (the "demedian" level).

    A running median over ``window`` readings follows a drifting background; the
    readings more than ``n_clip`` robust spreads from it (anomalies) are left out and
    the median retaken, ``rounds`` times, so an anomaly shorter than about half the
    window does not lift its own level. Gaps the clipping leaves are interpolated.

    Parameters
    ----------
    values : array_like
        Readings (mV or nT) of one line in recorded order; NaN are skipped.
    window : int
        Readings in the running window.
    n_clip : float
        Clipping half-width in robust standard deviations.
    rounds : int
        Clipping passes.

    Returns
    -------
    ndarray
        The level per reading (NaN only when the profile has no finite value).

    Examples
    --------
    A 40 mV anomaly on a background drifting 10 mV over 200 m: the level under the
    anomaly stays on the drift.

    >>> x = np.arange(2000) * 0.1
    >>> drift = 0.05 * x + np.random.default_rng(0).normal(0.0, 0.2, x.size)
    >>> bump = 40 * np.exp(-((x - 100) ** 2) / 0.5)
    >>> level = running_level(drift + bump, 151)
    >>> bool(abs(level[1000] - 0.05 * x[1000]) < 0.1)
    True
    """
    raw = np.asarray(values, float)
    if not np.isfinite(raw).any():
        return np.full(raw.size, np.nan)
    half = int(window) // 2
    pad = half if raw.size > 2 * half + 2 else 0
    if pad:
        # odd reflection about each end's local median: a slope runs on past the end, so
        # the running median does not bend towards the middle of the line there
        ends = [raw[: max(3, pad // 5)], raw[-max(3, pad // 5) :]]
        first, last = (np.nanmedian(e) if np.isfinite(e).any() else np.nanmedian(raw) for e in ends)
        raw = np.r_[2 * first - raw[pad:0:-1], raw, 2 * last - raw[-2 : -pad - 2 : -1]]
    v = pd.Series(raw)
    # a window longer than the line: the median of what there is
    least = max(1, min(max(3, window // 4), int(np.isfinite(raw).sum())))
    level = v.rolling(window, center=True, min_periods=least).median()
    for _ in range(rounds):
        residual = v - level
        if not np.isfinite(residual).any():
            break
        spread = 1.4826 * float(np.nanmedian(np.abs(residual - np.nanmedian(residual))))
        if not spread > 0:
            break
        kept = v.where(np.abs(residual) <= n_clip * spread)
        clipped = kept.rolling(window, center=True, min_periods=least).median()
        if clipped.isna().all():  # the clipping left too few readings anywhere
            break
        level = clipped
    # cells no window could take (gaps the clipping left): between their neighbours
    level = level.interpolate(limit_direction="both").fillna(float(np.nanmedian(raw)))
    level = level.to_numpy()
    return level[pad : level.size - pad]


def remove_level(values, *, line=None, min_per_line=50, window=None):
    """Subtract the anomaly-free background level, per line when lines are given.

    The level is :func:`processing.anomalies.background_level` (sigma-clipped
    median), so anomalies covering much of a line or survey do not lift it as they
    lift a plain median; with ``window``, it runs along each line
    (:func:`running_level`), following a drifting background. Lines with fewer than
    ``min_per_line`` readings take the survey-wide level.

    Parameters
    ----------
    values : array_like
        Readings (mV or nT) in recorded order; NaN stay NaN.
    line : array_like, optional
        Line label per reading (:func:`level_groups`).
    min_per_line : int
        Fewest readings for a line of its own level.
    window : int, optional
        Readings in the running level's window (:func:`level_window`); None: one
        level per line.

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
    if line is None and window is None:
        return out
    labels = np.zeros(v.shape, int) if line is None else np.asarray(line)
    for label in pd.unique(labels[ok]):
        member = ok & (labels == label)
        if member.sum() < min_per_line:
            continue
        if window is None:
            out[member] = v[member] - background_level(v[member])[0]
        else:
            out[member] = v[member] - running_level(v[member], window)
    return out


def levelled_readings(survey, easting, northing, channel, *, settings=None):
    """A channel's readings with the background level removed, and its noise.

    The first step of every channel in :func:`processing.workflow.process_survey`
    and in the gridding and dipole panels. One sensor: the survey-wide sigma-clipped
    level (:func:`remove_level`). A towed array (a ``sensor`` role): each sensor's own,
    running along its readings in recorded order (its coils sit at levels of their own
    and drift), a sigma-clipped running median over ``settings.level_length`` metres
    (:func:`running_level`) that leaves anomalies shorter than half that length whole.
    The fits then re-estimate the level per line (and sensor, :func:`level_groups`) from
    their residual (:func:`processing.anomalies.fit_anomalies`).

    Parameters
    ----------
    survey : Survey
        The survey.
    easting, northing : ndarray
        Corrected positions (m), one per row of the survey.
    channel : str
        Column of the readings (mV or nT).
    settings : AnomalySettings, optional
        Its ``level_length``; None: the defaults.

    Returns
    -------
    clean : ndarray
        Readings minus the level (mV or nT), NaN where the reading or position is missing.
    noise : float
        Instrument noise standard deviation (mV or nT), from along-track second
        differences of the usable readings (:func:`processing.anomalies.noise_level`).
        Slow wander (correlated noise, geology) is not in it: the levelled data's spread
        would hold it, but over a small dense survey that spread is the anomalies'
        (tens of times the noise); the fits' model selection counts it instead
        (:func:`processing.dipoles.effective_size`).
    """
    settings = settings_or_default(settings)
    values = survey.readings(channel)
    ok = np.isfinite(easting) & np.isfinite(northing) & np.isfinite(values)
    clean = np.full(values.shape, np.nan)
    sensor = survey.get("sensor")
    if sensor is None:
        # one sensor: the survey-wide level; over a short survey dense with anomalies a
        # running level would follow their tails (it cost simulated surveys a third of
        # their targets), and the fits take each line's level from their residual
        clean[ok] = remove_level(values[ok])
        return clean, noise_level(values[ok])
    # a towed array: each sensor along its recorded order, across lines (a short line
    # dense with anomalies holds too little background for a level of its own)
    labels = np.asarray(sensor).astype(str)[ok]
    window = level_window(easting[ok], northing[ok], settings.level_length, labels)
    clean[ok] = remove_level(values[ok], line=labels, window=window)
    return clean, noise_level(values[ok])
