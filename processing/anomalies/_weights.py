"""Data errors: each datum's standard deviation, noise and position error together.

Lengths in metres, data in the instrument's unit (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np

from ._gridding import Grid

__all__ = ["data_errors"]


def data_errors(grid, easting, northing, noise, position_error=0.02):
    """Standard deviation per datum: instrument noise and the position error's effect.

    A position off by δ misreads a datum by about |∇d|·δ ("effective variance"), so
    ``σ² = noise² + (position_error · |∇d|)²`` with the gradient taken from the
    channel's grid. On a strong anomaly's steep flanks a centimetre of position
    error misfits the data by many noise levels; in units of this error such a
    misfit is not a missed target.

    Parameters
    ----------
    grid : Grid
        The gridded channel.
    easting, northing : ndarray
        Data positions (m).
    noise : float
        Instrument noise standard deviation (data units).
    position_error : float
        Position standard deviation per axis (m).

    Returns
    -------
    ndarray
        Standard deviations (data units), finite and positive.

    Examples
    --------
    >>> from processing.anomalies import Grid
    >>> g = Grid(np.tile(np.arange(5.0), (5, 1)), np.arange(5.0), np.arange(4.0, -1, -1), 1.0)
    >>> data_errors(g, np.array([2.0]), np.array([2.0]), 0.03, position_error=0.04).round(3)
    array([0.05])
    """
    values = np.where(np.isfinite(grid.values), grid.values, 0.0)
    d_north, d_east = np.gradient(values, grid.spacing)
    slope = Grid(np.hypot(d_east, d_north), grid.easting, grid.northing, grid.spacing)
    gradient = np.nan_to_num(slope.sample(easting, northing))
    base = noise if np.isfinite(noise) and noise > 0 else 1e-12
    return np.sqrt(base**2 + (position_error * gradient) ** 2)
