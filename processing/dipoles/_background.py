"""Background removal before a dipole fit: the main field (magnetics) or the EMI baseline."""

from __future__ import annotations

import numpy as np

from .._validation import check_option
from ..errors import ColumnError, ValueRangeError
from ._forward import KINDS

__all__ = ["BACKGROUND_METHODS", "remove_background"]


#: Background estimators of :func:`remove_background`.
BACKGROUND_METHODS = ("median", "plane")


def remove_background(values, *, kind, line=None, method="median", easting=None, northing=None):
    """Remove the background level: the main field (magnetics) or the EMI baseline.

    Parameters
    ----------
    values : array_like
        Total field (nT) for ``kind="mag"`` or EMI response (mV) for ``"emi"``.
        NaN values are ignored and stay NaN.
    kind : str
        One of :data:`KINDS`.
    line : array_like, optional
        Survey-line label per value. When given, each line gets its own background
        (EMI baseline drift and magnetometer heading error differ by line).
    method : str
        One of :data:`BACKGROUND_METHODS`: ``"median"`` subtracts the median (robust
        against the anomalies, which cover a small part of a survey); ``"plane"``
        subtracts a least-squares plane in easting and northing (a regional
        gradient), refitted without the points more than three (scaled) median
        absolute deviations off the previous plane until the kept set settles.
        A strong dipole's far field still tilts the plane slightly.
    easting, northing : array_like, optional
        Coordinates (m), required for ``method="plane"``.

    Returns
    -------
    ndarray
        ``values`` minus the background.

    Examples
    --------
    >>> remove_background([50010.0, 50012.0, 50300.0, 50011.0, 50009.0], kind="mag")
    array([ -1.,   1., 289.,   0.,  -2.])
    >>> remove_background([1.0, 1.2, 5.0, 2.0, 2.1, 2.2], kind="emi", line=[1, 1, 1, 2, 2, 2])
    array([-0.2,  0. ,  3.8, -0.1,  0. ,  0.1])
    """
    check_option("kind", kind, KINDS)
    check_option("method", method, BACKGROUND_METHODS)
    values = np.asarray(values, dtype=np.float64)
    flat = values.ravel()
    groups = np.zeros(flat.size, dtype=int)
    if line is not None:
        line = np.asarray(line).ravel()
        if line.size != flat.size:
            raise ColumnError(
                f"line has {line.size} labels for {flat.size} values",
                column="line",
                fix="pass one line label per value",
            )
        groups = np.unique(line, return_inverse=True)[1].ravel()
    if method == "plane":
        if easting is None or northing is None:
            raise ValueRangeError(
                "method='plane' needs the coordinates of the values",
                fix="pass easting= and northing= (m), or use method='median'",
            )
        east = np.broadcast_to(np.asarray(easting, dtype=np.float64), values.shape).ravel()
        north = np.broadcast_to(np.asarray(northing, dtype=np.float64), values.shape).ravel()
    background = np.full(flat.size, np.nan)
    for group in np.unique(groups):
        member = np.flatnonzero((groups == group) & np.isfinite(flat))
        if member.size == 0:
            continue
        if method == "median":
            background[member] = np.median(flat[member])
            continue
        design = np.column_stack(
            [
                np.ones(member.size),
                east[member] - east[member].mean(),
                north[member] - north[member].mean(),
            ]
        )
        keep = np.ones(member.size, dtype=bool)
        for _ in range(10):  # converges in a handful of passes
            coef = np.linalg.lstsq(design[keep], flat[member][keep], rcond=None)[0]
            misfit = flat[member] - design @ coef
            mad = np.median(np.abs(misfit - np.median(misfit)))
            kept = np.abs(misfit) <= 3.0 * 1.4826 * mad
            if mad == 0 or np.array_equal(kept, keep) or kept.sum() < 3:
                break
            keep = kept
        background[member] = design @ coef
    return (flat - background).reshape(values.shape)
