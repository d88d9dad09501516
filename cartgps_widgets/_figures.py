"""The building blocks of the figures: a pyplot-free figure, an origin, map axes."""

from __future__ import annotations

import numpy as np

__all__ = ["figure", "label_axes", "map_origin"]


def figure(width=7.0, height=5.0, ncols=1, nrows=1, **kwargs):
    """A constrained-layout figure (inches) and its axes array, made without pyplot."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


def map_origin(easting, northing):
    """The floored south-west corner (m) of the points, subtracted on map axes."""
    e = np.asarray(easting, float)
    n = np.asarray(northing, float)
    if not np.isfinite(e).any():
        return 0.0, 0.0
    return float(np.floor(np.nanmin(e))), float(np.floor(np.nanmin(n)))


def label_axes(ax, origin, adjustable="datalim"):
    """Label map axes in metres from ``origin``, equal aspect."""
    ax.set_xlabel(f"easting − {origin[0]:.0f} (m)")
    ax.set_ylabel(f"northing − {origin[1]:.0f} (m)")
    ax.set_aspect("equal", adjustable=adjustable)
