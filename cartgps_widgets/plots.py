"""Static matplotlib figures of each step, shared by the panels and the report notebooks.

Every function returns a :class:`matplotlib.figure.Figure` made without pyplot,
so no backend (ipympl or other) is needed and no global figure state is kept;
:func:`to_png` renders one to PNG bytes for an ``ipywidgets.Image`` or a file.
"""

from __future__ import annotations

import io

import numpy as np

from ._figures import figure as _figure
from ._figures import label_axes as _label_axes
from ._figures import map_origin as _origin
from .deliverable_plots import coverage_figure, spacing_figure, targets_figure

__all__ = [
    "STATE_COLOURS",
    "to_png",
    "save_png",
    "track_figure",
    "methods_figure",
    "errors_figure",
    "segmentation_figure",
    "step_figure",
    "grid_figure",
    "dipole_figure",
    "herringbone_figure",
    "lag_misfit_figure",
    "decay_figure",
    "strongest_decays",
    "spacing_figure",
    "coverage_figure",
    "targets_figure",
]

#: Colour of each motion kind (and of rows without a fix).
STATE_COLOURS = {
    "forward": "#1f77b4",
    "detour-left": "#d62728",
    "detour-right": "#ff7f0e",
    "turn": "#2ca02c",
    "stopped": "#9467bd",
    "no-fix": "#7f7f7f",
}


def to_png(fig, dpi=90):
    r"""Render a figure to PNG bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    dpi : int
        Resolution (dots per inch).

    Returns
    -------
    bytes

    Examples
    --------
    >>> fig, _ = _figure(2, 2)
    >>> to_png(fig)[:4]
    b'\x89PNG'
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def save_png(fig, path, dpi=110):
    """Write a figure to a PNG file and return the path."""
    from pathlib import Path

    path = Path(path)
    path.write_bytes(to_png(fig, dpi=dpi))
    return path


def track_figure(easting, northing, corrected=None, *, truth=None, title="Fixes"):
    """Raw fixes, and the corrected track (and the true path) when given.

    Parameters
    ----------
    easting, northing : array_like
        Raw fixes (m).
    corrected : tuple of array_like, optional
        Corrected (easting, northing) (m).
    truth : tuple of array_like, optional
        True (easting, northing) (m).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(6.5, 5.5)
    ax = axes[0, 0]
    o = _origin(easting, northing)
    ax.plot(
        np.asarray(easting) - o[0],
        np.asarray(northing) - o[1],
        ".",
        ms=2,
        color="0.6",
        label="raw fixes",
    )
    if truth is not None:
        ax.plot(truth[0] - o[0], truth[1] - o[1], "-", lw=0.8, color="k", label="true path")
    if corrected is not None:
        ax.plot(
            np.asarray(corrected[0]) - o[0],
            np.asarray(corrected[1]) - o[1],
            "-",
            lw=1.0,
            color="C3",
            label="corrected",
        )
    _label_axes(ax, o)
    ax.set_title(title)
    ax.legend(loc="best", fontsize="small")
    return fig


def methods_figure(easting, northing, corrections, *, truth=None):
    """Corrected tracks of several methods side by side, with the raw fixes behind.

    Parameters
    ----------
    easting, northing : array_like
        Raw fixes (m).
    corrections : dict of str to (easting, northing)
        Corrected positions by method name (m).
    truth : tuple of array_like, optional
        True (easting, northing) (m), drawn in black.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(corrections) or ["raw"]
    ncols = min(3, len(names))
    nrows = int(np.ceil(len(names) / ncols))
    fig, axes = _figure(
        3.6 * ncols, 3.4 * nrows, ncols=ncols, nrows=nrows, sharex=True, sharey=True
    )
    o = _origin(easting, northing)
    for k, ax in enumerate(axes.ravel()):
        if k >= len(names):
            ax.set_axis_off()
            continue
        name = names[k]
        ax.plot(np.asarray(easting) - o[0], np.asarray(northing) - o[1], ".", ms=1, color="0.7")
        if truth is not None:
            ax.plot(truth[0] - o[0], truth[1] - o[1], "-", lw=0.6, color="k")
        if name in corrections:
            e, n = corrections[name]
            ax.plot(np.asarray(e) - o[0], np.asarray(n) - o[1], "-", lw=0.9, color="C3")
        ax.set_title(name)
        _label_axes(ax, o, adjustable="box")
    return fig


def errors_figure(errors):
    """Horizontal error of each method against the truth, per fix and as RMS.

    Parameters
    ----------
    errors : dict of str to array_like
        Per-fix horizontal error (m) by method name.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(10, 3.6, ncols=2, width_ratios=(3, 1))
    ax, bar = axes[0]
    names = list(errors)
    rms = []
    for k, name in enumerate(names):
        err = np.asarray(errors[name], float)
        ax.plot(100 * err, lw=0.7, color=f"C{k}", label=name)
        rms.append(100 * np.sqrt(np.nanmean(err**2)))
    ax.set_xlabel("fix")
    ax.set_ylabel("horizontal error (cm)")
    ax.legend(fontsize="small", ncols=min(len(names), 4) or 1)
    bar.bar(names, rms, color=[f"C{k}" for k in range(len(names))])
    bar.set_ylabel("RMS error (cm)")
    bar.tick_params(axis="x", rotation=45)
    return fig


def _state_lines(ax, e, n, states):
    # one polyline per run of equal states, so the colours do not blur
    change = np.flatnonzero(states[1:] != states[:-1]) + 1
    bounds = np.r_[0, change, len(states)]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        kind = str(states[a])
        stop = min(b + 1, len(states))  # join to the next run
        ax.plot(e[a:stop], n[a:stop], "-", lw=1.4, color=STATE_COLOURS.get(kind, "k"))


def _state_legend(ax, states):
    from matplotlib.lines import Line2D

    kinds = [k for k in STATE_COLOURS if k in set(map(str, states))]
    handles = [Line2D([], [], color=STATE_COLOURS[k], lw=2) for k in kinds]
    ax.legend(handles, kinds, loc="best", fontsize="small")


def segmentation_figure(easting, northing, states, posterior=None):
    """The track coloured by decoded motion, and the posterior of each kind per fix.

    Parameters
    ----------
    easting, northing : array_like
        Fixes (m).
    states : array_like of str
        Motion kind per fix.
    posterior : pandas.DataFrame, optional
        Probability of each kind per fix (columns are kinds).

    Returns
    -------
    matplotlib.figure.Figure
    """
    ncols = 1 if posterior is None else 2
    fig, axes = _figure(6.0 * ncols, 5.0, ncols=ncols)
    ax = axes[0, 0]
    e, n = np.asarray(easting, float), np.asarray(northing, float)
    o = _origin(e, n)
    states = np.asarray(states).astype(str)
    _state_lines(ax, e - o[0], n - o[1], states)
    _state_legend(ax, states)
    _label_axes(ax, o)
    ax.set_title("decoded motion")
    if posterior is not None:
        pax = axes[0, 1]
        values = np.nan_to_num(posterior.to_numpy(float))
        pax.stackplot(
            np.arange(len(posterior)),
            values.T,
            colors=[STATE_COLOURS.get(c, "k") for c in posterior.columns],
            labels=list(posterior.columns),
        )
        pax.set_xlim(0, len(posterior))
        pax.set_ylim(0, 1)
        pax.set_xlabel("fix")
        pax.set_ylabel("posterior probability")
        pax.set_title("posterior of each motion kind")
    return fig


def step_figure(easting, northing, states, index, posterior=None, expected=None, window=60):
    """One fix of the decoded sequence: where it is, its state, posterior and step.

    Parameters
    ----------
    easting, northing : array_like
        Fixes (m).
    states : array_like of str
        Motion kind per fix.
    index : int
        The current fix.
    posterior : dict of str to float, optional
        Posterior of each kind at the current fix.
    expected : tuple of float, optional
        Expected (easting, northing) step (m) of the current fix's state.
    window : int
        Fixes shown on each side of the current one in the close-up.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(11, 3.8, ncols=3, width_ratios=(1.2, 1.2, 1))
    overview, close, pax = axes[0]
    e, n = np.asarray(easting, float), np.asarray(northing, float)
    states = np.asarray(states).astype(str)
    o = _origin(e, n)
    _state_lines(overview, e - o[0], n - o[1], states)
    overview.plot(e[index] - o[0], n[index] - o[1], "o", ms=9, mfc="none", mec="k", mew=2)
    _label_axes(overview, o)
    overview.set_title("whole survey")
    a, b = max(0, index - window), min(len(e), index + window + 1)
    _state_lines(close, e[a:b] - o[0], n[a:b] - o[1], states[a:b])
    close.plot(e[a:b] - o[0], n[a:b] - o[1], ".", ms=3, color="0.3")
    close.plot(e[index] - o[0], n[index] - o[1], "o", ms=10, mfc="none", mec="k", mew=2)
    if index + 1 < len(e) and np.isfinite(e[index + 1]):
        close.annotate(
            "",
            xy=(e[index + 1] - o[0], n[index + 1] - o[1]),
            xytext=(e[index] - o[0], n[index] - o[1]),
            arrowprops=dict(arrowstyle="->", color="k", lw=1.5),
        )
    if expected is not None and np.all(np.isfinite(expected)):
        close.annotate(
            "",
            xy=(e[index] - o[0] + expected[0], n[index] - o[1] + expected[1]),
            xytext=(e[index] - o[0], n[index] - o[1]),
            arrowprops=dict(arrowstyle="->", color="C3", lw=1.5, ls="--"),
        )
    _label_axes(close, o)
    close.set_title(f"fix {index}: {states[index]} (black: step, red: expected)")
    _state_legend(close, states[a:b])
    if posterior:
        kinds = list(posterior)
        pax.barh(
            kinds,
            [posterior[k] for k in kinds],
            color=[STATE_COLOURS.get(k, "k") for k in kinds],
        )
        pax.set_xlim(0, 1)
        pax.invert_yaxis()
    pax.set_xlabel("posterior probability")
    pax.set_title("posterior at this fix")
    return fig


def grid_figure(grid, anomalies=None, fits=None, *, title=None, units=""):
    """A grid as an image (masked cells blank), with picks and fitted targets on top.

    Parameters
    ----------
    grid : processing.anomalies.Grid
    anomalies : pandas.DataFrame, optional
        Picks with ``easting``/``northing`` (m), drawn as crosses.
    fits : pandas.DataFrame, optional
        Fits with ``target_easting``/``target_northing`` (m), drawn as circles.
    title : str, optional
    units : str
        Colour bar label.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(6.0, 5.0)
    ax = axes[0, 0]
    west, east, south, north = grid.bounds
    o = (float(np.floor(west)), float(np.floor(south)))
    values = np.ma.masked_invalid(grid.values)
    finite = grid.values[np.isfinite(grid.values)]
    vmax = float(np.percentile(np.abs(finite), 99)) if finite.size else 1.0
    vmin = -vmax if finite.size and finite.min() < -0.05 * vmax else None
    image = ax.imshow(
        values,
        extent=(west - o[0], east - o[0], south - o[1], north - o[1]),
        origin="upper",
        cmap="RdBu_r" if vmin is not None else "viridis",
        vmin=vmin if vmin is not None else 0.0,
        vmax=vmax or 1.0,
        interpolation="nearest",
    )
    fig.colorbar(image, ax=ax, label=units or grid.channel)
    if anomalies is not None and len(anomalies):
        ax.plot(anomalies.easting - o[0], anomalies.northing - o[1], "k+", ms=9, label="picks")
    if fits is not None and len(fits):
        ax.plot(
            fits.target_easting - o[0],
            fits.target_northing - o[1],
            "o",
            mfc="none",
            mec="m",
            ms=9,
            mew=1.5,
            label="fitted dipoles",
        )
    if (anomalies is not None and len(anomalies)) or (fits is not None and len(fits)):
        ax.legend(loc="upper right", fontsize="small")
    _label_axes(ax, o)
    ax.set_title(title or f"{grid.channel} ({grid.spacing:g} m cells)")
    return fig


def dipole_figure(easting, northing, data, model, *, title="", units=""):
    """Data, model and residual of one fit window, as coloured points.

    Parameters
    ----------
    easting, northing : array_like
        Data positions (m).
    data, model : array_like
        Observed and predicted values (mV or nT).
    title : str
    units : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(11, 3.6, ncols=3, sharex=True, sharey=True)
    e, n = np.asarray(easting, float), np.asarray(northing, float)
    o = _origin(e, n)
    data, model = np.asarray(data, float), np.asarray(model, float)
    limit = float(np.nanmax(np.abs(np.r_[data, model]))) or 1.0
    for ax, values, name in zip(
        axes[0], (data, model, data - model), ("data", "model", "residual"), strict=True
    ):
        points = ax.scatter(
            e - o[0], n - o[1], c=values, s=8, cmap="RdBu_r", vmin=-limit, vmax=limit
        )
        ax.set_title(f"{title} {name}".strip())
        _label_axes(ax, o, adjustable="box")
    fig.colorbar(points, ax=axes[0].tolist(), label=units)
    return fig


def _lag_curve(ax, lags, misfit, lag=None, interval=None, unit="s"):
    ax.plot(lags, 100 * np.asarray(misfit), "k-", lw=1.2)
    ax.axvline(0.0, color="0.5", lw=0.8, ls=":", label="no lag")
    if interval is not None and np.all(np.isfinite(interval)):
        ax.axvspan(interval[0], interval[1], color="tab:blue", alpha=0.15, label="95 % interval")
    if lag is not None and np.isfinite(lag):
        ax.axvline(lag, color="tab:red", lw=1.2, label=f"lag {lag:.3f} {unit}")
    ax.set_xlabel(f"lag tried ({unit})")
    ax.set_ylabel("RMS misfit of matched peaks (cm)")
    ax.legend(loc="upper center", fontsize="small")


def lag_misfit_figure(lags, misfit, *, lag=None, interval=None, unit="s"):
    """The herringbone misfit against the lag tried (:class:`processing.positioning.LagEstimate`).

    Parameters
    ----------
    lags, misfit : array_like
        Lags tried (``unit``) and the RMS misfit (m) of the matched anomaly peaks at each.
    lag : float, optional
        The lag estimated or applied, marked.
    interval : (float, float), optional
        Its confidence interval, shaded.
    unit : str
        ``"s"``, or ``"m"`` along track.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(5.0, 3.2)
    _lag_curve(axes[0, 0], lags, misfit, lag, interval, unit)
    return fig


def herringbone_figure(before, after, centre, *, half_width=1.5, lag=None, unit="s", curve=None):
    """A grid before and after the lag correction, side by side around one anomaly.

    Parameters
    ----------
    before, after : processing.anomalies.Grid
        The channel gridded without and with the lag applied (same cells).
    centre : (float, float)
        Easting, northing (m) of the anomaly shown.
    half_width : float
        Half the side (m) of the square shown.
    lag : float, optional
        The lag applied (``unit``), for the titles.
    unit : str
        ``"s"``, or ``"m"`` along track.
    curve : (lags, misfit), optional
        The herringbone misfit against the lag tried, drawn in a third panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ncols = 3 if curve is not None else 2
    fig, axes = _figure(4.0 * ncols, 4.0, ncols=ncols)
    o = (float(np.floor(centre[0] - half_width)), float(np.floor(centre[1] - half_width)))
    finite = np.concatenate([g.values[np.isfinite(g.values)] for g in (before, after)])
    vmax = float(np.percentile(np.abs(finite), 99.5)) if finite.size else 1.0
    signed = finite.size and finite.min() < -0.05 * vmax
    titles = ("before: no lag", f"after: lag {lag:.3f} {unit}" if lag is not None else "after")
    for ax, g, title in zip(axes[0, :2], (before, after), titles, strict=True):
        west, east, south, north = g.bounds
        image = ax.imshow(
            np.ma.masked_invalid(g.values),
            extent=(west - o[0], east - o[0], south - o[1], north - o[1]),
            origin="upper",
            cmap="RdBu_r" if signed else "viridis",
            vmin=-vmax if signed else 0.0,
            vmax=vmax or 1.0,
            interpolation="nearest",
        )
        ax.set_xlim(centre[0] - half_width - o[0], centre[0] + half_width - o[0])
        ax.set_ylim(centre[1] - half_width - o[1], centre[1] + half_width - o[1])
        _label_axes(ax, o, adjustable="box")
        ax.set_title(f"{g.channel}, {title}")
    fig.colorbar(image, ax=list(axes[0, :2]), label=f"{after.channel} (level removed)")
    if curve is not None:
        _lag_curve(axes[0, 2], curve[0], curve[1], lag, None, unit)
        axes[0, 2].set_title("herringbone misfit")
    return fig


def strongest_decays(fits, gates, count=4):
    """The ``count`` gated fits strongest at the first gate (2·m1 + m2), strongest first.

    Parameters
    ----------
    fits : pandas.DataFrame
        Fit rows with ``m1_<gate>`` and ``m2_<gate>`` columns (a gated run's
        ``dipole_fits``); rows without them (a target kept single-gate) are left out.
    gates : sequence of str
        The gate names, first gate first.
    count : int
        How many to keep.

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> import pandas as pd
    >>> fits = pd.DataFrame({"m1_A": [1.0, 5.0, None], "m2_A": [2.0, 1.0, 9.0],
    ...                      "m1_B": [0.5, 2.0, None], "m2_B": [1.0, 0.4, 3.0]})
    >>> strongest_decays(fits, ["A", "B"], count=1).index.tolist()
    [1]
    """
    columns = [f"m{k}_{g}" for g in gates for k in (1, 2)]
    if not len(fits) or not set(columns) <= set(fits.columns):
        return fits.iloc[:0]
    gated = fits.dropna(subset=columns)
    strength = 2.0 * gated[f"m1_{gates[0]}"] + gated[f"m2_{gates[0]}"]
    return gated.loc[strength.sort_values(ascending=False).index[:count]]


def decay_figure(fits, gates, times, *, count=4):
    """m1 and m2 of the strongest targets against gate time, log-log (the TOI feature).

    Parameters
    ----------
    fits : pandas.DataFrame
        A gated run's fits (``m1_<gate>``, ``m2_<gate>``, ``decay_rate``; mV·m⁶).
    gates : sequence of str
        The gate names, first gate first.
    times : sequence of float
        Gate times (µs after the transmitter turn-off).
    count : int
        Targets drawn: the strongest at the first gate (:func:`strongest_decays`).

    Returns
    -------
    matplotlib.figure.Figure
        m1 solid, m2 dashed, one colour per target; the legend gives each target's
        ``anomaly_id`` and decay rate. Values that are not positive are not drawn.
    """
    fig, axes = _figure(6.0, 4.2)
    ax = axes[0, 0]
    t = np.asarray(times, dtype=float)
    chosen = strongest_decays(fits, gates, count)
    for k, (_, row) in enumerate(chosen.iterrows()):
        colour = f"C{k}"
        rate = row.get("decay_rate", np.nan)
        label = f"target {row.get('anomaly_id', k)}: decay rate {rate:.2f}"
        for which, style in (("m1", "-"), ("m2", "--")):
            values = np.array([row[f"{which}_{g}"] for g in gates], dtype=float)
            shown = values > 0
            ax.plot(t[shown], values[shown], style, marker="o", color=colour,
                    label=label if which == "m1" else None)  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("gate time (µs after turn-off)")
    ax.set_ylabel("polarisability (mV·m⁶): m1 solid, m2 dashed")
    ax.set_title("decay across the time gates")
    if len(chosen):
        ax.legend(fontsize="small")
    return fig
