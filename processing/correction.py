"""One entry point over every position-correction method: :func:`correct`.

A correction never moves, drops or reorders rows: it returns corrected
easting and northing for every input row (NaN where the row has no fix) plus,
for the motion-aware methods, the decoded motion state and segment of each fix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import filters
from .errors import SurveyError

__all__ = ["METHODS", "DEFAULT_ORDER", "Correction", "correct"]

#: Correction methods, the CLI's ``--method`` choices. ``auto`` picks the best the data allows.
METHODS = ("auto", "raw", "lpf", "linear-predictive")
#: Filter order used when none is given (the report's LPF-6 baseline).
DEFAULT_ORDER = 6


@dataclass(eq=False)
class Correction:
    """Corrected positions of a survey, row for row.

    Attributes
    ----------
    easting, northing : numpy.ndarray
        Corrected position of every input row (m); NaN where the row has no fix.
    method : str
        The method that ran (``auto`` resolved to a concrete one).
    parameters : dict
        Every parameter the method used, for provenance.
    motion_state : numpy.ndarray of str or None
        Decoded motion kind per row (motion-aware methods only).
    segment_id : numpy.ndarray of int or None
        Motion segment per row, -1 where the row has no fix (motion-aware methods only).
    """

    easting: np.ndarray
    northing: np.ndarray
    method: str
    parameters: dict = field(default_factory=dict)
    motion_state: np.ndarray | None = None
    segment_id: np.ndarray | None = None

    def __len__(self):
        return len(self.easting)


def _resolve(method, survey):
    if method not in METHODS:
        raise SurveyError(
            f"unknown correction method {method!r}",
            path=getattr(survey, "source", None),
            fix=f"choose one of {', '.join(METHODS)}",
        )
    if method == "auto":
        # The best method implemented so far; later methods take over here.
        return "lpf"
    return method


def _on_fixes(func, survey):
    """Apply ``func(values)`` to easting and northing over the fixes only, in recorded order.

    Rows without a fix are skipped, not treated as gaps: the filter runs over
    the sequence of valid fixes, as the report's filters run over measurements.
    """
    ok = survey.has_fix
    east = np.full(len(survey), np.nan)
    north = np.full(len(survey), np.nan)
    east[ok] = func(survey.easting[ok])
    north[ok] = func(survey.northing[ok])
    return east, north


def correct(survey, method="auto", *, order=None, window="rectangular"):
    """Correct the GPS positions of a survey.

    Parameters
    ----------
    survey : Survey
        The survey, as read by :func:`processing.read_survey`.
    method : str
        One of :data:`METHODS`:

        * ``raw``: positions as recorded;
        * ``lpf``: the report's baseline, a non-causal low-pass filter of order
          ``order`` (default 6) with the given ``window``, over the fixes in
          recorded order, across line changes, skipping rows without a fix;
        * ``linear-predictive``: the report's causal linear predictor of order
          ``order`` (default 6), over the fixes in recorded order;
        * ``auto`` (default): the best method the data allows.
    order : int, optional
        Filter order (number of samples besides the current one).
    window : {"rectangular", "triangular", "hamming"}
        Low-pass window (``lpf`` only).

    Returns
    -------
    Correction
        Corrected easting/northing for every row (m).

    Examples
    --------
    >>> import pandas as pd
    >>> from processing import Survey
    >>> e = [0.0, 0.05, 0.13, 0.15, 0.2]
    >>> fixes = pd.DataFrame({"easting": e, "northing": [0.0, 0.01, -0.01, 0.0, 0.0],
    ...                       "has_fix": True})
    >>> s = Survey(fixes, table=fixes[["easting", "northing"]], crs="EPSG:32616")
    >>> c = correct(s, method="lpf", order=2)
    >>> c.method, c.easting.round(3).tolist()
    ('lpf', [0.0, 0.06, 0.11, 0.16, 0.2])
    """
    resolved = _resolve(method, survey)
    params = {"method": resolved, "requested_method": method}
    if resolved == "raw":
        east, north = survey.easting.copy(), survey.northing.copy()
    elif resolved == "lpf":
        k = DEFAULT_ORDER if order is None else order
        if window not in filters.WINDOWS:
            raise SurveyError(
                f"unknown window {window!r}", fix=f"choose one of {', '.join(filters.WINDOWS)}"
            )
        east, north = _on_fixes(lambda v: filters.lowpass(v, k, window), survey)
        params.update(order=k, window=window)
    elif resolved == "linear-predictive":
        k = DEFAULT_ORDER if order is None else order
        east, north = _on_fixes(lambda v: filters.linear_predictive(v, k), survey)
        params.update(order=k)
    return Correction(east, north, resolved, params)
