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
from .smoother import adaptive_track_smooth

__all__ = ["METHODS", "DEFAULT_ORDER", "HMM_ORDERS", "Correction", "correct", "segment_lowpass"]

#: Correction methods, the CLI's ``--method`` choices. ``auto`` picks the best the data allows.
METHODS = ("auto", "raw", "lpf", "linear-predictive", "hmm", "smoother")
#: Filter order used when none is given (the report's LPF-6 baseline).
DEFAULT_ORDER = 6
#: The report's segment-adaptive orders (section 4.4): LPF-6 on forward motion, LPF-2 elsewhere.
HMM_ORDERS = {"forward": 6, "stopped": 6, "detour-left": 2, "detour-right": 2, "turn": 2}
#: Radius of curvature (m) the smoother allows on each motion kind, before scaling by the step.
#: Forward passes are nearly rigid; turns follow the half circle between passes.
SMOOTHER_RADIUS = {"forward": 200.0, "stopped": 200.0, "detour-left": 200.0, "detour-right": 200.0}
#: The smoother follows a track off its decoded motion only where it strays by more than
#: this (m) on average over a few fixes: less is taken for mast tilt and smoothed away.
MIN_MISFIT = 0.07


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
        # The best method the data allows: the motion-guided smoother.
        return "smoother"
    return method


def segment_lowpass(values, segment_id, orders, window="rectangular"):
    """Low-pass filter each motion segment on its own, with its own order.

    Windows are truncated at segment boundaries (they shrink symmetrically
    there, as at the ends of the record), so motion of one kind never smears
    into another.

    Parameters
    ----------
    values : array_like
        Coordinate per fix (m), fixes only, in recorded order.
    segment_id : array_like of int
        Segment of each fix; a change of value is a boundary.
    orders : array_like of int
        Filter order per fix (constant within a segment).
    window : str
        Low-pass window.

    Returns
    -------
    numpy.ndarray
        Filtered coordinate (m).

    Examples
    --------
    >>> segment_lowpass([0.0, 1.0, 2.0, 9.0, 9.0, 9.0], [0, 0, 0, 1, 1, 1], [2] * 6)
    array([0., 1., 2., 9., 9., 9.])
    """
    v = np.asarray(values, dtype=float)
    seg = np.asarray(segment_id)
    orders = np.asarray(orders, dtype=int)
    boundaries = np.flatnonzero(seg[1:] != seg[:-1]) + 1
    # A NaN between segments is a gap for the filter: windows shrink there.
    spread = np.insert(v, boundaries, np.nan)
    keep = np.ones(spread.shape[0], bool)
    keep[boundaries + np.arange(boundaries.size)] = False
    out = np.full(v.shape, np.nan)
    for k in np.unique(orders):
        here = orders == k
        out[here] = filters.lowpass(spread, int(k), window)[keep][here]
    return out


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


def correct(survey, method="auto", *, order=None, window="rectangular", motion=None):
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
        * ``hmm``: the report's adaptive filtering (section 4.4): the cart-motion
          HMM decodes the motion, then LPF-6 runs on forward segments and
          LPF-2 on detours and turns, windows truncated at segment boundaries;
        * ``smoother``: a Kalman/RTS smoother whose dynamics follow the decoded
          motion (:mod:`processing.smoother`), robust to outliers and gaps;
        * ``auto`` (default): the best method the data allows.
    order : int, optional
        Filter order (number of samples besides the current one).
    window : {"rectangular", "triangular", "hamming"}
        Low-pass window (``lpf`` and ``hmm``).
    motion : dict, optional
        Parameters of :class:`processing.motion.CartMotionHMM` (``hmm`` and
        ``smoother``), e.g. ``{"step": 0.05, "pass_spacing": 0.5}``.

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
    elif resolved in ("hmm", "smoother"):
        try:
            return _motion_guided(survey, resolved, params, window=window, motion=motion)
        except SurveyError as err:
            if method != "auto":
                raise
            # Too few consecutive fixes for a motion model: auto falls back to the baseline.
            fallback = correct(survey, "lpf", order=order, window=window)
            fallback.parameters.update(requested_method="auto", fallback_reason=str(err))
            return fallback
    return Correction(east, north, resolved, params)


def _fit_motion(survey, motion):
    from .motion import CartMotionHMM

    model = CartMotionHMM(**(motion or {}))
    return model.fit(survey.easting, survey.northing)


def _segment_ids(model, n):
    seg = np.full(n, -1, dtype=np.int64)
    for i, row in enumerate(model.segments_.itertuples(index=False)):
        seg[row.start : row.stop] = i
    return seg


def _motion_guided(survey, method, params, *, window, motion):
    """The ``hmm`` and ``smoother`` methods: decode the motion, then filter by segment."""
    model = _fit_motion(survey, motion)
    n = len(survey)
    ok = survey.has_fix
    states = np.asarray(model.states_, dtype=object)
    seg = _segment_ids(model, n)
    east = np.full(n, np.nan)
    north = np.full(n, np.nan)
    if method == "hmm":
        orders = np.array([HMM_ORDERS.get(k, 2) for k in states[ok]])
        east[ok] = segment_lowpass(survey.easting[ok], seg[ok], orders, window)
        north[ok] = segment_lowpass(survey.northing[ok], seg[ok], orders, window)
        params.update(orders=HMM_ORDERS, window=window)
    else:
        q, reset, free = _smoother_dynamics(states[ok], seg[ok], model)
        sigma = float(model.sigma_)
        east[ok], north[ok], loosened = adaptive_track_smooth(
            survey.easting[ok],
            survey.northing[ok],
            sigma=sigma,
            process=q,
            reset=reset,
            free_process=free,
            min_misfit=MIN_MISFIT,
        )
        params.update(sigma=sigma, radius=SMOOTHER_RADIUS, loosened_fixes=int(loosened.sum()))
    params.update(
        step=float(model.step_), azimuth=float(model.azimuth_), sigma_motion=float(model.sigma_)
    )
    return Correction(east, north, method, params, motion_state=states, segment_id=seg)


def _smoother_dynamics(states, seg, model):
    """Process noise per step and velocity resets at segment hand-overs.

    A path of radius R sampled every ``step`` metres turns its velocity by
    step²/R per sample: that acceleration, squared, is the process variance.
    """
    step = float(model.step_)
    turn_radius = float(model.pass_spacing) / 2
    radius = np.array([SMOOTHER_RADIUS.get(k, turn_radius) for k in states], dtype=float)
    q = (step**2 / radius) ** 2
    # the step into fix i may be as free as the freer of its two ends
    q[1:] = np.maximum(q[1:], q[:-1])
    reset = np.zeros(len(states))
    change = np.flatnonzero(seg[1:] != seg[:-1]) + 1
    reset[change] = (2 * step) ** 2
    free = (step**2 / turn_radius) ** 2
    return q, reset, free
