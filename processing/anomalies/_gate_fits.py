"""Several EMI time gates of one sensor: the first gate's targets refitted on every gate.

:func:`fit_anomalies` picks, groups and fits the first gate (the strongest, and a column of
the survey, so positions, lag and sensor offsets are those of a single-gate run on it);
:func:`refit_gates` then fits each kept target on every gate with one shared position and
axis and ``(m1, m2)`` per gate (:func:`processing.dipoles.fit_gates`), on each gate's window
minus the other targets' models, backfitted with each gate's level per line. Lengths in
metres, data in mV, gate times in µs (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np

from ..dipoles import fit_gates
from ..errors import SurveyError
from ._backfit import window
from ._gridding import grid as make_grid
from ._levels import level_window, levelled_readings, remove_level
from ._neighbours import FixTree
from ._selection import fit_position
from ._weights import data_errors

__all__ = ["refit_gates"]


def _models_near(fits, east, north, height, index, reach, n_gates, tree):
    """Sum of the gate fits' predictions (index.size, n_gates) within ``reach`` (m).

    ``index`` holds sorted rows of ``tree`` (a :class:`FixTree`), which finds each fit's.
    """
    total = np.zeros((index.size, n_gates))
    e, n = east[index], north[index]
    for fit in fits:
        if fit is None:
            continue
        near = tree.near(index, fit_position(fit), reach)
        if near.size:
            total[near] += fit.predict(e[near], n[near], float(height))
    return total


def refit_gates(survey, fitted, east, north, *, gates, times, height, spacing, settings, line=None):
    """Refit the first gate's fits on every gate: a shared position, m1 and m2 per gate.

    Parameters
    ----------
    survey : Survey
        The survey (each gate's column is levelled as the first gate's was).
    fitted : AnomalyFits
        :func:`fit_anomalies` of the first gate.
    east, north : ndarray
        The sensor's corrected positions (m), one per survey row.
    gates : sequence of str
        The gate columns, the first the one ``fitted`` is of.
    times : sequence of float
        Gate times (µs).
    height : float
        Sensor height (m).
    spacing : float
        Grid spacing (m) of the gates' grids (their data errors' gradients).
    settings : AnomalySettings
    line : array_like, optional
        Line label per row, for each gate's level per line.

    Returns
    -------
    list of tuple
        ``(meta, GateFit, n_dipoles)`` rows for :func:`fits_table`, the meta of
        ``fitted.rows`` with ``gates`` (the names, comma-separated) and ``reliable``
        re-judged; a target whose window is too small keeps its single-gate row.
    """
    if not fitted.rows:
        return []
    n_gates = len(gates)
    levelled = [levelled_readings(survey, east, north, g, settings=settings) for g in gates]
    clean = np.column_stack([c for c, _ in levelled])
    noise = [float(s) for _, s in levelled]
    ok = np.isfinite(east) & np.isfinite(north) & np.all(np.isfinite(clean), axis=1)
    sd = np.full(clean.shape, np.nan)
    index = np.flatnonzero(ok)
    for k in range(n_gates):
        if settings.weighted("emi"):
            g = make_grid(east[index], north[index], clean[index, k], spacing=spacing)
            error = settings.position_error("emi")
            sd[index, k] = data_errors(g, east[index], north[index], noise[k], error)
        else:
            sd[index, k] = 1.0
    tree = FixTree(east, north, ok)  # one k-d tree: no pass over every reading per target
    references = [fit for _, fit, _ in fitted.rows]
    # the gate fits' positions (NaN while a target has none)
    moved = np.full((len(references), 2), np.nan)
    # the first gate's background level on top of the levelled readings, as fitted
    level = np.zeros(clean.shape)
    level[:, 0] = fitted.level
    gate_fits = [None] * len(references)
    reach = settings.model_reach
    # each target's window is the single-gate fit's (around its pick) and its own: a fit
    # off a narrow swath would otherwise centre a window holding too few readings
    picks = fitted.picks.drop_duplicates("anomaly_id").set_index("anomaly_id")
    anchors = [picks.loc[meta["anomaly_id"], ["easting", "northing"]].to_numpy(float)
               for meta, _, _ in fitted.rows]  # fmt: skip
    for _ in range(settings.sweeps):
        for i, reference in enumerate(references):
            centre = fit_position(gate_fits[i] or reference)
            near = window(east, north, ok, [anchors[i], centre], fitted.radius, tree)
            # the others that can reach the window: within radius + reach of a centre
            gap = np.minimum(*(np.hypot(*(moved - c).T) for c in (anchors[i], centre)))
            close = gap <= (fitted.radius + reach) * (1 + 1e-9)
            others = [gate_fits[j] for j in np.flatnonzero(close) if j != i]
            data = (
                clean[near]
                - level[near]
                - _models_near(others, east, north, height, near, reach, n_gates, tree)
            )
            start = (gate_fits[i] or reference).parameters
            try:
                gate_fits[i] = fit_gates(
                    east[near],
                    north[near],
                    float(height),
                    data,
                    gates=gates,
                    times=times,
                    centre=centre,
                    start=start,
                    noise=sd[near] if settings.weighted("emi") else None,
                    depth_bounds=settings.depth_bounds,
                )
            except SurveyError:
                gate_fits[i] = None  # too few data in every gate: the single-gate row stays
            moved[i] = fit_position(gate_fits[i]) if gate_fits[i] is not None else np.nan
        # each gate's level per line, from what every fit leaves (as the backfit does)
        residual = clean[index] - level[index]
        residual -= _models_near(gate_fits, east, north, height, index, reach, n_gates, tree)
        labels = None if line is None else np.asarray(line)[index]
        running = survey.get("sensor") is not None  # a towed array's sensors drift
        run = (
            level_window(east[index], north[index], settings.level_length, labels)
            if running
            else None
        )
        for k in range(n_gates):
            change = residual[:, k] - remove_level(residual[:, k], line=labels, window=run)
            level[index, k] += change
    rows = []
    for (meta, reference, count), fit in zip(fitted.rows, gate_fits, strict=True):
        if fit is None:
            rows.append((meta, reference, count))
            continue
        reliable = fit.coherence >= settings.min_coherence and fit.converged
        rows.append(({**meta, "gates": ",".join(gates), "reliable": bool(reliable)}, fit, count))
    return rows
