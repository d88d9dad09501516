"""GPS position filters of the report (section 3.1) and the path curvature (section 2.1.1).

All filters work on one coordinate at a time, as the report's do: call them on
easting and on northing separately. They accept a 1-D array, or a 2-D array of
shape (n_samples, n_series) filtered along axis 0, which the Monte Carlo
studies use to filter many realizations at once. NaN marks a missing value.
"""

from __future__ import annotations

import numpy as np

from .._options import WINDOWS
from .._validation import check_count
from ..errors import SurveyError

__all__ = ["WINDOWS", "lowpass", "linear_predictive", "curvature", "window_taps"]


def _check_order(order, *, even):
    """The filter order k as an int: a whole number >= 0, even for the centred low-pass."""
    return check_count(
        "filter order",
        order,
        0,
        parity="even" if even else None,
        why=" (k+1 taps, centred)",
        fix="pass e.g. --order 6",
    )


def window_taps(order, window="rectangular"):
    """The k+1 tap weights of a low-pass filter of order k, normalised to sum 1.

    Parameters
    ----------
    order : int
        Filter order k (even); the window has k+1 taps.
    window : {"rectangular", "triangular", "hamming"}
        Tap shape: equal weights, ``scipy.signal.windows.triang`` or
        ``scipy.signal.windows.hamming`` (symmetric).

    Returns
    -------
    numpy.ndarray
        The weights, shape (k+1,).

    Examples
    --------
    >>> window_taps(2, "triangular")
    array([0.25, 0.5 , 0.25])
    """
    from scipy import signal  # imported here: it costs half a second at start-up

    order = _check_order(order, even=True)
    n = order + 1
    if window == "rectangular":
        w = np.ones(n)
    elif window == "triangular":
        w = signal.windows.triang(n)
    elif window == "hamming":
        w = signal.windows.hamming(n, sym=True) if n > 1 else np.ones(1)
    else:
        raise SurveyError(f"unknown window {window!r}", fix=f"choose one of {', '.join(WINDOWS)}")
    return w / w.sum()


def _run_extent(valid):
    """Samples available on each side of every sample within its run of valid values.

    Returns ``left`` and ``right``: how many consecutive valid samples precede
    and follow each sample along axis 0 (0 at the ends of a run).
    """
    n = valid.shape[0]
    idx = np.arange(n).reshape((n,) + (1,) * (valid.ndim - 1))
    idx = np.broadcast_to(idx, valid.shape)
    # index of the last invalid sample at or before i (-1 if none)
    last_bad = np.maximum.accumulate(np.where(valid, -1, idx), axis=0)
    left = idx - last_bad - 1
    # index of the first invalid sample at or after i (n if none)
    next_bad = np.flip(
        np.minimum.accumulate(np.flip(np.where(valid, n, idx), axis=0), axis=0), axis=0
    )
    right = next_bad - idx - 1
    return left, right


def lowpass(values, order=6, window="rectangular"):
    """Non-causal low-pass (moving-average) filter of the report's section 3.1.1.

    Each output sample is the weighted mean of the k+1 samples centred on it.
    At the ends of the record, and next to missing values, the window shrinks
    symmetrically (to order 2h, where h is the number of valid samples on the
    shorter side), so that it stays centred and never reaches across a gap.

    Parameters
    ----------
    values : array_like
        Coordinates (m), shape (n,) or (n, n_series); NaN marks missing values,
        which stay NaN.
    order : int
        Filter order k, even; k+1 taps. 0 returns the input.
    window : {"rectangular", "triangular", "hamming"}
        Tap weights (see :func:`window_taps`).

    Returns
    -------
    numpy.ndarray
        Filtered values, same shape as ``values`` (m).

    Examples
    --------
    >>> lowpass([0.0, 1.0, 5.0, 3.0, 4.0], order=2)
    array([0., 2., 3., 4., 4.])
    """
    from scipy import ndimage

    order = _check_order(order, even=True)
    window_taps(0, window)  # validates the window name
    x = np.asarray(values, dtype=float)
    valid = np.isfinite(x)
    filled = np.where(valid, x, 0.0)
    left, right = _run_extent(valid)
    half_here = np.minimum(np.minimum(left, right), order // 2)
    out = np.where(valid, x, np.nan)
    for h in range(1, order // 2 + 1):
        where = valid & (half_here == h)
        if not where.any():
            continue
        # The window of order 2h only reaches valid samples where half_here == h,
        # so the zeros put in place of missing values never enter.
        smooth = ndimage.correlate1d(filled, window_taps(2 * h, window), axis=0, mode="constant")
        out = np.where(where, smooth, out)
    return out


#: Values (samples x series x taps) handled per chunk by :func:`linear_predictive`.
_CHUNK_VALUES = 1 << 21


def _predictor_taps(npts):
    """Weights of the least-squares line through ``npts`` equally spaced samples, at the last.

    The line's value at the last abscissa is linear in the samples:
    z̄ + α (m_last − m̄) with α = Σ (m_j − m̄)(z_j − z̄) / Σ (m_j − m̄)²,
    i.e. weights 1/p + (m_j − m̄)(m_last − m̄) / Σ (m_j − m̄)², which add up to 1.
    """
    offset = np.arange(npts, dtype=float) - (npts - 1) / 2
    return 1.0 / npts + offset * offset[-1] / np.sum(offset * offset)


def linear_predictive(values, order=6):
    """Causal linear predictive filter of the report's section 3.1.2.

    At sample i a least-squares line z = α m + β is fitted to the current and
    the previous ``order`` samples against measurement number m, and evaluated
    at m = i. At the start of the record (or after a gap) fewer samples are
    used; with fewer than three the line passes through the data, so the first
    two values pass through unchanged.

    Parameters
    ----------
    values : array_like
        Coordinates (m), shape (n,) or (n, n_series); NaN marks missing values.
    order : int
        Number k of previous samples used (k+1 points in all).

    Returns
    -------
    numpy.ndarray
        Filtered values, same shape as ``values`` (m).

    Examples
    --------
    >>> linear_predictive([0.0, 1.0, 2.0, 3.0, 10.0], order=2)
    array([0., 1., 2., 3., 9.])
    """
    order = _check_order(order, even=False)
    x = np.asarray(values, dtype=float)
    valid = np.isfinite(x)
    left, _ = _run_extent(valid)
    npts = np.maximum(np.minimum(left, order), 0) + 1  # points in the fit, current one included
    if order < 2 or x.size == 0:
        return np.where(valid, x, np.nan)  # fewer than three points: the line passes through
    n = x.shape[0]
    series = x.reshape(n, -1)
    points = npts.reshape(n, -1)
    out = series.copy()
    # Zeros before the record stand for samples no window reaches (npts stops it first).
    filled = np.where(np.isfinite(series), series, 0.0)
    padded = np.concatenate([np.zeros((order, series.shape[1])), filled])
    taps = {p: _predictor_taps(p) for p in range(3, order + 2)}
    rows = max(1, _CHUNK_VALUES // (series.shape[1] * (order + 1)))
    for start in range(0, n, rows):
        stop = min(start + rows, n)
        # window[i, s, j] = sample start+i-order+j of series s, j = 0..order
        window = np.lib.stride_tricks.sliding_window_view(
            padded[start : stop + order], order + 1, axis=0
        )
        here = series[start:stop]
        for p, w in taps.items():
            sel = points[start:stop] == p
            if not sel.any():
                continue
            # The current fix is the local origin: the sums are of offsets of a few
            # metres at most, so UTM-sized coordinates lose no digits however long the record.
            offsets = window[sel][:, order + 1 - p :] - here[sel][:, None]
            out[start:stop][sel] = here[sel] + offsets @ w
    return np.where(valid, out.reshape(x.shape), np.nan)


def curvature(easting, northing):
    """Path curvature κ = |ẋÿ − ẏẍ| / |v|³ of the report's section 2.1.1.

    Derivatives are taken numerically with respect to sample number
    (``numpy.gradient``, second order inside, first order at the ends).

    Parameters
    ----------
    easting, northing : array_like
        Path coordinates (m), shape (n,).

    Returns
    -------
    numpy.ndarray
        Curvature (1/m), shape (n,).

    Examples
    --------
    >>> t = np.linspace(0, np.pi, 200)
    >>> k = curvature(2 * np.cos(t), 2 * np.sin(t))
    >>> bool(np.allclose(k[2:-2], 0.5, rtol=1e-3))
    True
    """
    x = np.asarray(easting, dtype=float)
    y = np.asarray(northing, dtype=float)
    dx, dy = np.gradient(x), np.gradient(y)
    ddx, ddy = np.gradient(dx), np.gradient(dy)
    speed = np.hypot(dx, dy)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.abs(dx * ddy - dy * ddx) / speed**3
