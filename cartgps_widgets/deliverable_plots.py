"""Figures of the deliverables: field QC's spacing, the coverage and its gaps, the dig list.

Re-exported by :mod:`cartgps_widgets.plots` (``plots.coverage_figure`` and so on), which
the report notebook and the panels call; made without pyplot as the others are.
"""

from __future__ import annotations

import numpy as np

from ._figures import figure as _figure
from ._figures import label_axes as _label_axes
from ._figures import map_origin as _origin

__all__ = ["coverage_figure", "spacing_figure", "targets_figure"]


def spacing_figure(spacing, threshold, *, share=None):
    """Histogram of the along-track spacing (m) with the QC threshold as a line.

    Parameters
    ----------
    spacing : array_like
        Along-track steps (m): :attr:`processing.anomalies.SurveyQC.spacing`.
    threshold : float
        The spacing objective (m), ``QCSettings.max_sample_spacing_m``.
    share : float, optional
        The share of steps over it, for the title.
    """
    fig, axes = _figure(6.5, 3.6)
    ax = axes[0, 0]
    spacing = np.asarray(spacing, float)
    spacing = spacing[np.isfinite(spacing)]
    if spacing.size:
        top = max(float(np.quantile(spacing, 0.995)), 1.5 * threshold)
        ax.hist(np.clip(spacing, 0, top), bins=60, range=(0, top), color="#1f77b4")
    ax.axvline(threshold, color="#d62728", lw=1.5, label=f"objective {threshold:g} m")
    ax.set_xlabel("along-track spacing between readings (m)")
    ax.set_ylabel("steps")
    over = "" if share is None else f": {100 * share:.1f} % over {threshold:g} m"
    ax.set_title(f"Along-track spacing{over}")
    ax.legend()
    return fig


def _draw_area(ax, geometry, origin, **style):
    """Fill a shapely (multi)polygon, holes kept, shifted by ``origin`` (m)."""
    import shapely
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    for part in shapely.get_parts(geometry):
        if part.geom_type != "Polygon" or part.is_empty:
            continue
        rings = [part.exterior, *part.interiors]
        path = Path.make_compound_path(
            *(Path(np.asarray(r.coords) - origin, closed=True) for r in rings)
        )
        ax.add_patch(PathPatch(path, **style))


def coverage_figure(coverage, *, title="Coverage"):
    """The swept area, the survey boundary and the gaps (hatched), as the GeoPackage has them.

    Parameters
    ----------
    coverage : processing.anomalies.Coverage
        As :func:`processing.anomalies.survey_coverage` returns it (``ProcessResult.coverage``).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(6.5, 5.5)
    ax = axes[0, 0]
    west, south, _, _ = coverage.boundary.bounds if not coverage.boundary.is_empty else (0, 0, 0, 0)
    o = np.array([np.floor(west), np.floor(south)])
    _draw_area(ax, coverage.boundary, o, facecolor="none", edgecolor="k", lw=1.0)
    _draw_area(ax, coverage.covered, o, facecolor="#56B4E9", edgecolor="none", alpha=0.6)
    for gap in coverage.gaps.geometry:
        _draw_area(ax, gap, o, facecolor="none", edgecolor="#D55E00", hatch="////", lw=0.8)
    ax.autoscale_view()
    _label_axes(ax, o)
    p = coverage.parameters
    fraction = "" if coverage.fraction is None else f": {100 * coverage.fraction:.1f}% covered"
    ax.set_title(f"{title}{fraction}, {len(coverage.gaps)} gaps ({p.get('footprint_m')} m swath)")
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor="#56B4E9", alpha=0.6, label="swept"),
        Patch(facecolor="none", edgecolor="k", label=f"boundary ({p.get('boundary_source')})"),
        Patch(facecolor="none", edgecolor="#D55E00", hatch="////", label="gap"),
    ]
    ax.legend(handles=handles, loc="best", fontsize="small")
    return fig


def targets_figure(targets, grid=None, *, count=None, title="Dig list"):
    """The dig list on a map: each target, its radius_95 circle to scale, its id and rank.

    Parameters
    ----------
    targets : pandas.DataFrame
        :func:`processing.anomalies.dig_list` (``easting_m``, ``northing_m``,
        ``radius_95_m``, ``target_id``, ``rank``, ``channels``).
    grid : processing.anomalies.Grid, optional
        A channel's grid drawn underneath (grey).
    count : int, optional
        Label only the first ``count`` ranks (all drawn).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.patches import Circle

    fig, axes = _figure(6.5, 5.5)
    ax = axes[0, 0]
    if len(targets):
        o = _origin(targets.easting_m.to_numpy(float), targets.northing_m.to_numpy(float))
    elif grid is not None:
        o = (float(np.floor(grid.bounds[0])), float(np.floor(grid.bounds[2])))
    else:
        o = (0.0, 0.0)
    if grid is not None:
        west, east, south, north = grid.bounds
        ax.imshow(
            np.ma.masked_invalid(grid.values),
            extent=(west - o[0], east - o[0], south - o[1], north - o[1]),
            origin="upper",
            cmap="Greys",
            interpolation="nearest",
        )
    colours = {"emi+mag": "#CC0000", "emi": "#0072B2", "mag": "#E69F00"}
    for row in targets.itertuples():
        x, y = row.easting_m - o[0], row.northing_m - o[1]
        colour = colours.get(row.channels, "k")
        if np.isfinite(row.radius_95_m):
            ax.add_patch(Circle((x, y), row.radius_95_m, fill=False, ec=colour, ls="--", lw=1))
        ax.plot(x, y, "D", color=colour, ms=4)
        if count is None or row.rank <= count:
            ax.annotate(f"{row.target_id} #{row.rank}", (x, y), xytext=(4, 4),
                        textcoords="offset points", fontsize=7)  # fmt: skip
    for name, colour in colours.items():
        ax.plot([], [], "D", color=colour, ms=4, label=name)
    ax.plot([], [], "--", color="k", lw=1, label="radius_95")
    ax.legend(loc="upper right", fontsize="small")
    _label_axes(ax, o)
    ax.set_title(title)
    return fig
