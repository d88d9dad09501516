"""The report's GPS filter study as tidy tables (sections 4.2 and 4.3).

:func:`gps_filter_study` reproduces the filter study: the low-pass filters (one per
window of :data:`processing.positioning.WINDOWS`) and the linear predictive filter, of
orders 2 to 20, applied to noisy fixes along every idealized path of the report's
Fig. 1, for three error variances and three error correlations.

The study is a list of independent, seeded :class:`FilterTask` objects, one per
(path, variance, correlation); :func:`run_filter_task` runs one of them, all its
realizations at once (the filters take arrays of shape (500, realizations)), and is a
pure function of the task, so that tasks can be shipped to any scheduler.

Seeds: a task's noise comes from
``numpy.random.SeedSequence(seed, spawn_key=(path_index, variance_key, correlation_key))``,
where ``path_index`` is the path's position in
:data:`processing.simulation.IDEALIZED_PATHS` and the two keys are the bit patterns of the
variance and the correlation as IEEE doubles. This is what ``SeedSequence(seed).spawn``
does with a grid index, except that the key is the task's identity in the full grid
rather than its position in whichever subset is run: a task gives the same numbers
alone, in a subset or in the full study, and different tasks draw independent noise.

"Mean RMS error", as in the report, is the mean over realizations of the
per-realization RMS error across the 500 measurements.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import check_realizations
from ..errors import SurveyError
from ..io import write_csv_tables
from ..positioning import WINDOWS, linear_predictive, lowpass
from ..simulation import IDEALIZED_PATHS, gps_errors, idealized_curvature, idealized_path
from ..workflow import map_tasks
from ._common import float_key

__all__ = [
    "STUDY_METHODS",
    "DEFAULT_VARIANCES",
    "DEFAULT_CORRELATIONS",
    "DEFAULT_ORDERS",
    "PROFILE_PATH",
    "PROFILE_CORRELATION",
    "PROFILE_ORDERS",
    "CONSTANT_CURVATURE_PATHS",
    "BEST_ORDER_CORRELATION",
    "FilterTask",
    "FilterStudy",
    "make_filter_tasks",
    "run_filter_task",
    "gps_filter_study",
    "check_report_findings",
]

#: Filter methods of the study: the low-pass filter (with a window) and the linear predictor.
STUDY_METHODS = ("lpf", "linear-predictive")
#: The report's error variances per axis (units², the paths having 1-unit steps).
DEFAULT_VARIANCES = (0.01, 0.1, 1.0)
#: The report's error correlations r.
DEFAULT_CORRELATIONS = (0.0, 0.5, 0.9)
#: The report's filter orders.
DEFAULT_ORDERS = tuple(range(2, 21, 2))
#: RMS error against measurement number (Figs. 28-30) is kept for this path ...
PROFILE_PATH = "sine-2"
#: ... at this correlation ...
PROFILE_CORRELATION = 0.5
#: ... for the rectangular low-pass filter of these orders.
PROFILE_ORDERS = (6, 12, 18)
#: The constant-curvature paths of the report's Fig. 31.
CONSTANT_CURVATURE_PATHS = ("line", "arc-1/8", "arc-1/4", "arc-1/2", "arc-3/4", "circle")
#: Correlation of the curvature and best-order analyses (report section 4.3).
BEST_ORDER_CORRELATION = 0.5

_SUMMARY_COLUMNS = [
    "path",
    "variance",
    "correlation",
    "method",
    "window",
    "order",
    "rms_easting",
    "rms_northing",
    "rms_distance",
    "rms_distance_se",
]
_PROFILE_COLUMNS = [
    "path",
    "variance",
    "correlation",
    "method",
    "window",
    "order",
    "measurement",
    "rms_easting",
    "rms_northing",
    "rms_distance",
]
_BEST_COLUMNS = ["path", "curvature", "variance", "correlation", "best_order", "rms_distance"]
_GROUP = ["method", "window", "order"]


@dataclass(frozen=True)
class FilterTask:
    """One independent cell of the filter study: a path, a variance, a correlation.

    Parameters
    ----------
    path : str
        One of :data:`processing.simulation.IDEALIZED_PATHS`.
    variance : float
        GPS error variance per axis (units²).
    correlation : float
        Correlation r of the easting and northing errors.
    realizations : int
        Number of independent noise realizations.
    orders : tuple of int
        Filter orders (even, for the low-pass filters).
    windows : tuple of str
        Low-pass windows (from :data:`processing.positioning.WINDOWS`).
    seed : int
        Root seed of the study.
    profile : tuple of (str, str or None, int)
        (method, window, order) whose RMS error against measurement number is kept.
    """

    path: str
    variance: float
    correlation: float
    realizations: int
    orders: tuple
    windows: tuple
    seed: int
    profile: tuple = field(default=())

    @property
    def spawn_key(self):
        """The task's key below the root seed (see the module docstring)."""
        return (
            IDEALIZED_PATHS.index(self.path),
            float_key(self.variance),
            float_key(self.correlation),
        )

    def seed_sequence(self):
        """The task's own ``numpy.random.SeedSequence``."""
        return np.random.SeedSequence(self.seed, spawn_key=self.spawn_key)


def _check_grid(realizations, seed, paths, variances, correlations, orders, windows):
    check_realizations(realizations, minimum=2)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SurveyError(f"seed must be a whole number >= 0, got {seed!r}", fix="pass seed=0")
    for name in paths:
        if name not in IDEALIZED_PATHS:
            raise SurveyError(
                f"unknown idealized path {name!r}", fix=f"choose from {', '.join(IDEALIZED_PATHS)}"
            )
    for window in windows:
        if window not in WINDOWS:
            raise SurveyError(f"unknown window {window!r}", fix=f"choose from {', '.join(WINDOWS)}")
    for order in orders:
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
            raise SurveyError(
                f"filter orders must be whole numbers >= 0, got {order!r}",
                fix="pass e.g. orders=range(2, 21, 2)",
            )
        if order % 2:
            raise SurveyError(
                f"the low-pass filter orders must be even (k+1 centred taps), got {order}",
                fix=f"use {order - 1} or {order + 1}",
            )
    for v in variances:
        if not (np.isfinite(v) and v >= 0):
            raise SurveyError(f"variances must be finite and >= 0, got {v!r}", fix="e.g. 0.1")
    for r in correlations:
        if not (np.isfinite(r) and -1 < r < 1):
            raise SurveyError(
                f"correlations must lie strictly between -1 and 1, got {r!r}", fix="e.g. 0.5"
            )
    for name, values in (("paths", paths), ("variances", variances), ("orders", orders)):
        if len(values) == 0:
            raise SurveyError(f"{name} is empty", fix=f"pass at least one of {name}")
    if len(correlations) == 0:
        raise SurveyError("correlations is empty", fix="pass at least one correlation")


def make_filter_tasks(
    *,
    realizations=100,
    seed=0,
    paths=IDEALIZED_PATHS,
    variances=DEFAULT_VARIANCES,
    correlations=DEFAULT_CORRELATIONS,
    orders=DEFAULT_ORDERS,
    windows=WINDOWS,
):
    """The independent tasks of the filter study, one per (path, variance, correlation).

    Parameters
    ----------
    realizations, seed, paths, variances, correlations, orders, windows
        As for :func:`gps_filter_study`.

    Returns
    -------
    list of FilterTask
        In grid order: paths, then variances, then correlations.

    Examples
    --------
    >>> tasks = make_filter_tasks(realizations=10)
    >>> len(tasks), tasks[0].path, tasks[0].variance, tasks[0].correlation
    (99, 'line', 0.01, 0.0)
    """
    try:
        variances = tuple(float(v) for v in variances)
        correlations = tuple(float(r) for r in correlations)
    except (TypeError, ValueError):
        raise SurveyError(
            f"variances and correlations must be numbers, got {variances!r} and {correlations!r}",
            fix="pass e.g. variances=(0.01, 0.1, 1.0), correlations=(0.0, 0.5, 0.9)",
        ) from None
    paths, windows = tuple(paths), tuple(windows)
    orders = tuple(int(k) if isinstance(k, np.integer) else k for k in orders)
    _check_grid(realizations, seed, paths, variances, correlations, orders, windows)
    tasks = []
    for path in paths:
        for variance in variances:
            for correlation in correlations:
                profile = ()
                if (
                    path == PROFILE_PATH
                    and np.isclose(correlation, PROFILE_CORRELATION)
                    and "rectangular" in windows
                ):
                    profile = tuple(("lpf", "rectangular", k) for k in PROFILE_ORDERS)
                tasks.append(
                    FilterTask(
                        path=path,
                        variance=variance,
                        correlation=correlation,
                        realizations=int(realizations),
                        orders=orders,
                        windows=windows,
                        seed=int(seed),
                        profile=profile,
                    )
                )
    return tasks


def _rms_rows(task, method, window, order, err_e, err_n):
    """Summary row of one filter on one task: mean over realizations of per-realization RMS."""
    sq_e, sq_n = err_e**2, err_n**2
    rms_e = np.sqrt(sq_e.mean(axis=0))
    rms_n = np.sqrt(sq_n.mean(axis=0))
    rms_d = np.sqrt((sq_e + sq_n).mean(axis=0))
    return {
        "path": task.path,
        "variance": task.variance,
        "correlation": task.correlation,
        "method": method,
        "window": window,
        "order": order,
        "rms_easting": rms_e.mean(),
        "rms_northing": rms_n.mean(),
        "rms_distance": rms_d.mean(),
        "rms_distance_se": rms_d.std(ddof=1) / np.sqrt(len(rms_d)),
    }


def run_filter_task(task):
    """Run one task of the filter study: all its filters on all its realizations.

    Every filter sees the same noise realizations (drawn from the task's own seed,
    realization after realization, with :func:`processing.simulation.gps_errors`).

    Parameters
    ----------
    task : FilterTask
        The cell of the study to run.

    Returns
    -------
    dict of str to pandas.DataFrame
        ``"summary"``: one row per (method, window, order), columns as
        :attr:`FilterStudy.summary`; ``"by_measurement"``: RMS error across
        realizations at each measurement for the task's ``profile`` filters.

    Examples
    --------
    >>> task = make_filter_tasks(realizations=5, paths=["line"], variances=[0.1],
    ...                          correlations=[0.0], orders=[4])[0]
    >>> summary = run_filter_task(task)["summary"]
    >>> summary["method"].tolist()
    ['lpf', 'lpf', 'lpf', 'linear-predictive']
    >>> summary["window"].tolist()
    ['rectangular', 'triangular', 'hamming', nan]
    """
    true_e, true_n = idealized_path(task.path)
    n = len(true_e)
    rng = np.random.default_rng(task.seed_sequence())
    noise = gps_errors(n * task.realizations, task.variance, task.correlation, rng)
    noise = noise.reshape(task.realizations, n, 2)  # realization after realization
    meas_e = true_e[:, None] + noise[:, :, 0].T  # (n, realizations)
    meas_n = true_n[:, None] + noise[:, :, 1].T

    wanted = set(task.profile)
    rows, profiles = [], []

    def record(method, window, order, fe, fn):
        err_e, err_n = fe - true_e[:, None], fn - true_n[:, None]
        rows.append(_rms_rows(task, method, window, order, err_e, err_n))
        if (method, window, order) in wanted:
            sq_e, sq_n = (err_e**2).mean(axis=1), (err_n**2).mean(axis=1)
            profiles.append(
                pd.DataFrame(
                    {
                        "path": task.path,
                        "variance": task.variance,
                        "correlation": task.correlation,
                        "method": method,
                        "window": window,
                        "order": order,
                        "measurement": np.arange(n),
                        "rms_easting": np.sqrt(sq_e),
                        "rms_northing": np.sqrt(sq_n),
                        "rms_distance": np.sqrt(sq_e + sq_n),
                    }
                )
            )

    for order in task.orders:
        for window in task.windows:
            record(
                "lpf",
                window,
                order,
                lowpass(meas_e, order, window),
                lowpass(meas_n, order, window),
            )
        record(
            "linear-predictive",
            None,
            order,
            linear_predictive(meas_e, order),
            linear_predictive(meas_n, order),
        )
    summary = pd.DataFrame(rows, columns=_SUMMARY_COLUMNS)
    if profiles:
        by_measurement = pd.concat(profiles, ignore_index=True)
    else:
        by_measurement = pd.DataFrame(columns=_PROFILE_COLUMNS)
    return {"summary": summary, "by_measurement": by_measurement}


def _nearest(values, target):
    values = np.asarray(sorted(set(values)), dtype=float)
    return float(values[np.argmin(np.abs(values - target))])


def _best_order(summary):
    """Fig. 31: the rectangular LPF order with the least mean RMS distance error."""
    pick = summary[
        (summary["method"] == "lpf")
        & (summary["window"] == "rectangular")
        & summary["path"].isin(CONSTANT_CURVATURE_PATHS)
    ]
    if pick.empty:
        return pd.DataFrame(columns=_BEST_COLUMNS)
    r = _nearest(pick["correlation"], BEST_ORDER_CORRELATION)
    pick = pick[pick["correlation"] == r]
    best = pick.loc[pick.groupby(["path", "variance"], sort=False)["rms_distance"].idxmin()]
    best = best.rename(columns={"order": "best_order"})
    best["curvature"] = [idealized_curvature(p) for p in best["path"]]
    best = best.sort_values(["curvature", "variance"], kind="stable")
    return best[_BEST_COLUMNS].reset_index(drop=True)


@dataclass(eq=False)
class FilterStudy:
    """Results of :func:`gps_filter_study`, as tidy tables.

    Attributes
    ----------
    summary : pandas.DataFrame
        One row per (path, variance, correlation, method, window, order):
        ``rms_easting``, ``rms_northing``, ``rms_distance`` (units) are the mean over
        realizations of each realization's RMS error across the 500 measurements
        (the report's "mean RMS error", Figs. 11-27), ``rms_distance_se`` the standard
        error of that mean. ``window`` is missing (NaN) for the linear predictor.
    by_measurement : pandas.DataFrame
        Figs. 28-30: RMS error across realizations at each ``measurement`` (0-based)
        for path sine-2, correlation 0.5, the rectangular LPF of orders 6, 12, 18.
    best_order : pandas.DataFrame
        Fig. 31: for the rectangular LPF on the constant-curvature paths at
        correlation 0.5, the ``best_order`` and its ``rms_distance`` for each
        ``variance``, with the path's ``curvature`` (1/unit).
    parameters : dict
        The arguments of the run.
    """

    summary: pd.DataFrame
    by_measurement: pd.DataFrame
    best_order: pd.DataFrame
    parameters: dict = field(default_factory=dict)

    def to_csv(self, path, *, overwrite=True):
        """Write ``summary`` to ``path`` and the other tables beside it, all or none.

        Parameters
        ----------
        path : str or Path
            The summary CSV; ``<stem>_by_measurement.csv`` and ``<stem>_best_order.csv``
            go in the same folder.
        overwrite : bool
            Whether existing files may be replaced.

        Returns
        -------
        list of Path
            The three files written.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> study = gps_filter_study(realizations=2, paths=["line"], variances=[0.1],
        ...                          correlations=[0.5], orders=[2], progress=False)
        >>> with tempfile.TemporaryDirectory() as d:
        ...     [p.name for p in study.to_csv(pathlib.Path(d) / "filters.csv")]
        ['filters.csv', 'filters_by_measurement.csv', 'filters_best_order.csv']
        """
        path = Path(path)
        tables = (
            (self.summary, path),
            (self.by_measurement, path.with_name(f"{path.stem}_by_measurement.csv")),
            (self.best_order, path.with_name(f"{path.stem}_best_order.csv")),
        )
        return write_csv_tables(tables, overwrite=overwrite)


def gps_filter_study(
    *,
    realizations=100,
    seed=0,
    paths=IDEALIZED_PATHS,
    variances=DEFAULT_VARIANCES,
    correlations=DEFAULT_CORRELATIONS,
    orders=DEFAULT_ORDERS,
    windows=WINDOWS,
    scheduler=None,
    progress=True,
):
    """The report's GPS filter study (sections 4.2 and 4.3, Figs. 11-31).

    Parameters
    ----------
    realizations : int
        Independent noise realizations per (path, variance, correlation), >= 2.
    seed : int
        Root seed; each task derives its own (see the module docstring).
    paths : sequence of str
        Idealized paths (:data:`processing.simulation.IDEALIZED_PATHS`).
    variances : sequence of float
        GPS error variances per axis (units²).
    correlations : sequence of float
        Correlations r of the easting and northing errors.
    orders : sequence of int
        Filter orders (even).
    windows : sequence of str
        Low-pass windows (:data:`processing.positioning.WINDOWS`).
    scheduler : None, str or distributed.Client
        Where the tasks run (see :data:`LOCAL_SCHEDULERS`): None for Dask's local
        scheduler on this machine's cores, ``"tcp://HOST:PORT"`` for a cluster.
    progress : None, bool or callable
        ``True`` (the default): a ``tqdm.auto`` bar over the tasks (``TQDM_DISABLE=1``
        silences it); ``None``/``False``: silent; a callable: ``progress(fraction,
        message)`` as tasks finish (``docs/conventions.md``, Progress).

    Returns
    -------
    FilterStudy

    Examples
    --------
    >>> study = gps_filter_study(realizations=4, paths=["line"], variances=[0.1],
    ...                          correlations=[0.0], orders=[2, 8], progress=False)
    >>> rect = study.summary.query("window == 'rectangular'")
    >>> bool(rect["rms_distance"].is_monotonic_decreasing)  # noise only: longer is better
    True
    """
    tasks = make_filter_tasks(
        realizations=realizations,
        seed=seed,
        paths=paths,
        variances=variances,
        correlations=correlations,
        orders=orders,
        windows=windows,
    )
    results = map_tasks(run_filter_task, tasks, scheduler, progress, desc="filter study")
    summary = pd.concat([r["summary"] for r in results], ignore_index=True)
    profiles = [r["by_measurement"] for r in results if len(r["by_measurement"])]
    by_measurement = (
        pd.concat(profiles, ignore_index=True)
        if profiles
        else pd.DataFrame(columns=_PROFILE_COLUMNS)
    )
    parameters = {
        "realizations": realizations,
        "seed": seed,
        "paths": list(dict.fromkeys(t.path for t in tasks)),
        "variances": list(dict.fromkeys(t.variance for t in tasks)),
        "correlations": list(dict.fromkeys(t.correlation for t in tasks)),
        "orders": list(tasks[0].orders),
        "windows": list(tasks[0].windows),
    }
    return FilterStudy(summary, by_measurement, _best_order(summary), parameters)


# --------------------------------------------------------------------------- findings

#: Relative spread of the mean RMS error across correlations accepted as "no change".
CORRELATION_TOLERANCE = 0.05
#: ... or this many standard errors of the difference, when sampling noise is larger.
CORRELATION_SE_MULTIPLE = 4.5


def _finding_correlation(summary):
    name = "correlation does not change the RMS error"
    if summary["correlation"].nunique() < 2:
        return name, False, "not evaluable: the study has a single correlation"
    keys = ["path", "variance", "method", "window", "order"]
    g = summary.groupby(keys, dropna=False)
    mean = g["rms_distance"].mean()
    spread = g["rms_distance"].max() - g["rms_distance"].min()
    se = g["rms_distance_se"].max() * np.sqrt(2)  # se of a difference of two cells
    rel = spread / mean
    z = spread / se
    ok = (rel <= CORRELATION_TOLERANCE) | (z <= CORRELATION_SE_MULTIPLE)
    worst = rel.idxmax()
    evidence = (
        f"relative spread of the mean RMS distance error across r = "
        f"{sorted(summary['correlation'].unique().tolist())} over {len(rel)} "
        f"(path, variance, filter, order) cells: median {100 * rel.median():.2f} %, "
        f"max {100 * rel.max():.2f} % ({worst[0]}, σ²={worst[1]}, {worst[2]} "
        f"{worst[3] if isinstance(worst[3], str) else ''} order {worst[4]}); "
        f"largest spread {z.max():.2f} standard errors; "
        f"cells beyond both {100 * CORRELATION_TOLERANCE:.0f} % and "
        f"{CORRELATION_SE_MULTIPLE} SE: {int((~ok).sum())}"
    )
    return name, bool(ok.all()), evidence


def _finding_curvature(summary):
    name = "curvature hurts more at low noise"
    variances = sorted(summary["variance"].unique())
    if not {"line", "circle"} <= set(summary["path"]) or len(variances) < 2:
        return name, False, "not evaluable: needs the line and circle paths and two variances"
    r = _nearest(summary["correlation"], BEST_ORDER_CORRELATION)
    s = summary[summary["correlation"] == r]
    low, high = variances[0], variances[-1]
    parts, ok = [], True
    for (method, window), g in s.groupby(["method", "window"], dropna=False, sort=False):
        rise = {}
        for v in (low, high):
            line = g[(g["path"] == "line") & (g["variance"] == v)].set_index("order")
            circle = g[(g["path"] == "circle") & (g["variance"] == v)].set_index("order")
            rise[v] = (circle["rms_distance"] / line["rms_distance"] - 1).mean()
        ok &= bool(rise[low] > rise[high])
        label = method if window is None or window != window else f"{method} {window}"
        parts.append(
            f"{label}: {100 * rise[low]:+.1f} % at σ²={low} vs {100 * rise[high]:+.1f} %"
            f" at σ²={high}"
        )
    evidence = (
        f"mean over orders of the relative increase in mean RMS distance error from the "
        f"line to the circle (r={r}): " + "; ".join(parts)
    )
    return name, ok, evidence


def _finding_best_order(best):
    name = "best order grows with noise"
    if best.empty or best["variance"].nunique() < 2:
        return name, False, "not evaluable: needs the rectangular LPF and two variances"
    parts, ok = [], True
    for path, g in best.groupby("path", sort=False):
        orders = g.sort_values("variance")["best_order"].to_numpy()
        ok &= bool(np.all(np.diff(orders) >= 0))
        parts.append(f"{path}: {' → '.join(str(int(k)) for k in orders)}")
    variances = ", ".join(f"{v:g}" for v in sorted(best["variance"].unique()))
    evidence = f"best rectangular LPF order at σ² = {variances}: " + "; ".join(parts)
    return name, ok, evidence


def check_report_findings(study):
    """Check the report's three findings on a filter study.

    1. Correlation does not change the RMS error (section 4.2): for every path,
       variance, filter and order, the mean RMS distance error varies across the
       correlations by at most 5 %, or by at most 4.5 standard errors of a
       difference (sampling noise, with few realizations).
    2. Curvature hurts more at low noise (section 4.3): the relative increase of the
       mean RMS distance error from the line to the circle, averaged over orders, is
       larger at the smallest variance than at the largest, for every filter.
    3. The best order grows with noise (Fig. 31): for the rectangular LPF on each
       constant-curvature path, the best order does not decrease as the variance grows.

    Parameters
    ----------
    study : FilterStudy
        The output of :func:`gps_filter_study`.

    Returns
    -------
    pandas.DataFrame
        One row per finding: ``finding`` (str), ``holds`` (bool), ``evidence`` (str).

    Examples
    --------
    >>> study = gps_filter_study(realizations=3, paths=["line", "circle"],
    ...                          variances=[0.01, 1.0], correlations=[0.0, 0.9],
    ...                          orders=[4, 12], windows=["rectangular"], progress=False)
    >>> check_report_findings(study)["holds"].tolist()
    [True, True, True]
    """
    rows = [
        _finding_correlation(study.summary),
        _finding_curvature(study.summary),
        _finding_best_order(study.best_order),
    ]
    return pd.DataFrame(rows, columns=["finding", "holds", "evidence"])
