"""One channel's anomalies fitted with dipoles: :func:`fit_anomalies`, the one fitting path.

:func:`processing.workflow.process_survey`, the report and the dipoles panel all call
it. Lengths in metres, data in the instrument's unit (``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from .._progress import as_progress
from ..dipoles import cancelling, refine_joint
from ._backfit import backfit_channel, model_near, window
from ._gridding import grid as make_grid
from ._group_map import GroupMap
from ._grouping import group_labels, join_picks, pick_anomalies
from ._neighbours import FixTree
from ._selection import dedupe, distances_to, fit_position, nearest_point, physical_fits
from ._settings import settings_or_default
from ._targets import pick
from ._weights import data_errors

__all__ = ["AnomalyFits", "fit_anomalies", "fits_table", "refit_close"]


def fits_table(rows):
    """Tidy one row per dipole from a list of (meta, DipoleFit, n_dipoles) tuples.

    Columns: ``fit_id`` (the row number, 0-based: the dig list's ``emi_fit_id`` and
    ``mag_fit_id``), ``kind``, ``channel``, ``group_id``, ``n_dipoles``, ``target_easting``,
    ``target_northing``, ``depth`` (m), the model parameters and their 1-σ
    uncertainties (``<name>_sd``) — the axis as ``axis_inclination`` and
    ``axis_azimuth`` (degrees, ``docs/conventions.md``) —, ``misfit``, ``coherence``, ``n_points``,
    ``m2_m1`` (EMI) and ``converged``; any other key of ``meta`` (e.g.
    ``anomaly_id``, ``reliable``) becomes a column too.
    """
    records = []
    for fit_id, (meta, fit, n_dipoles) in enumerate(rows):
        rec = {"fit_id": fit_id, **meta}
        rec["n_dipoles"] = n_dipoles
        for name, value in fit.parameters.items():
            rec[name] = float(value)
        for name, value in fit.uncertainties.items():
            rec[f"{name}_sd"] = float(value)
        rec.update(
            misfit=float(fit.misfit),
            coherence=float(fit.coherence),
            n_points=int(fit.n_points),
            m2_m1=float(fit.m2_m1) if fit.m2_m1 is not None else np.nan,
            converged=bool(fit.converged),
        )
        records.append(rec)
    return pd.DataFrame.from_records(records)


@dataclass(eq=False)
class AnomalyFits:
    """What :func:`fit_anomalies` made of one channel.

    Attributes
    ----------
    picks : pandas.DataFrame
        Every pick (:func:`processing.anomalies.pick_anomalies`), those of the residual
        rounds included.
    rows : list of tuple
        ``(meta, DipoleFit, n_dipoles)`` per kept dipole, for :func:`fits_table`.
    level : ndarray
        Level (data units, per datum) removed on top of the levelled readings.
    radius : float
        The fit window radius (m).
    sd : numpy.ndarray or None
        Each datum's error the fits weighed it by (data units; NaN where unusable).
    """

    picks: pd.DataFrame
    rows: list
    level: np.ndarray
    radius: float
    sd: np.ndarray | None = None

    @property
    def fits(self):
        """The fits as a table (:func:`fits_table`)."""
        return fits_table(self.rows)


def refit_close(
    kind, east, north, height, clean, level, fits, *, radius, sd, fit_kwargs, settings, tree=None
):
    """Refit fits closer than ``settings.close_distance`` together, with the joint position search.

    A close pair fitted within its group often ends with the stronger target's
    dipole between the two and the weaker one off to the side; the search of
    :func:`processing.dipoles.refine_joint` (``search=True``) moves both over
    position grids with their linear parts solved jointly, on the data within
    ``radius`` of them minus every other fit's model. Chains of more than
    ``settings.close_max`` fits are left as they are (the search grows as their
    square), and so is a refit that turns separate fits into a cancelling pair
    (:func:`processing.dipoles.cancelling`).

    Parameters
    ----------
    kind : {"emi", "mag"}
        Channel kind.
    east, north : ndarray
        Data positions (m), every survey row.
    height : float
        Sensor height (m).
    clean, level : ndarray
        Levelled readings and the level removed on top of them (data units, per row).
    fits : list of DipoleFit
        The fits of the channel.
    radius : float
        Fit window radius (m).
    sd : ndarray
        Standard deviation per datum (:func:`processing.anomalies.data_errors`), used
        when ``settings.weighted(kind)``.
    fit_kwargs : dict
        Further arguments of :func:`processing.dipoles.refine_joint` (bounds, field).
    settings : AnomalySettings
    tree : FixTree, optional
        The usable data (finite positions and ``clean``) in a k-d tree; None: built here.

    Returns
    -------
    list of DipoleFit
        ``fits`` with each refitted close set replaced, in the given order.
    """
    if len(fits) < 2:
        return list(fits)
    if tree is None:
        tree = FixTree(east, north, np.isfinite(east) & np.isfinite(north) & np.isfinite(clean))
    points = np.array([fit_position(f) for f in fits])
    labels = group_labels(points[:, 0], points[:, 1], 0.5 * settings.close_distance)
    reach = settings.model_reach
    fit_tree = cKDTree(points)
    out = list(fits)
    for g in np.unique(labels):
        members = np.flatnonzero(labels == g)
        if not 2 <= members.size <= settings.close_max:
            continue
        index = window(east, north, None, points[members], radius, tree)
        if index.size < settings.min_window_points:
            continue
        # the others within reach of the window: within radius + reach of a member
        near = set()
        for p in points[members]:
            near.update(fit_tree.query_ball_point(p, (radius + reach) * (1 + 1e-9)))
        others = [fits[j] for j in sorted(near) if j not in members]
        data = (
            clean[index]
            - level[index]
            - model_near(others, east, north, height, index, reach, tree)
        )
        flat = (east[index], north[index], np.full(index.size, float(height)))
        before = [fits[j] for j in members]
        joint = refine_joint(
            kind,
            *flat,
            data,
            before,
            noise=sd[index] if settings.weighted(kind) else None,
            search=True,
            **fit_kwargs,
        )
        if cancelling(joint, *flat, data) and not cancelling(before, *flat, data):
            continue  # two dipoles with large opposite moments: keep the separate fits
        for j, fit in zip(members, joint, strict=True):
            out[j] = fit
    return out


def fit_anomalies(
    kind,
    channel,
    easting,
    northing,
    clean,
    noise,
    grid,
    *,
    height,
    line=None,
    running_level=False,
    field_inclination=None,
    field_declination=None,
    settings=None,
    picks=None,
    progress=None,
    workers=None,
    scheduler=None,
):
    """Pick one channel and fit its anomalies with dipoles: the fitting of ``cartgps process``.

    The picks are grouped (windows that overlap); each datum is weighted by
    :func:`processing.anomalies.data_errors` (``settings.weighted(kind)``); every group
    is fitted jointly and backfitted ``settings.sweeps`` times with the background
    level re-estimated per line (:func:`processing.anomalies.backfit_channel`);
    ``settings.residual_rounds`` times the residual is picked for missed targets, which
    join their nearest group; fits at a depth bound (the shallowest kept when strong,
    ``physical_fits``) or within
    ``settings.dedupe_distance`` of a stronger one are dropped; last, close fits are
    refitted together (:func:`refit_close`, ``settings.refits_close(kind)``).

    Parameters
    ----------
    kind : {"emi", "mag"}
        Channel kind.
    channel : str
        Channel name.
    easting, northing : ndarray
        Corrected positions (m), one per survey row.
    clean, noise
        From :func:`processing.anomalies.levelled_readings`.
    grid : Grid
        The channel's grid (:func:`processing.anomalies.grid_channel`); its spacing is
        the residual grids'.
    height : float
        Sensor height above the ground (m).
    line : array_like, optional
        Line label per row, for the per-line level.
    running_level : bool
        Whether that level also runs along each line (a towed array's sensors drift).
    field_inclination, field_declination : float, optional
        Earth's field direction (degrees), for a magnetic channel.
    settings : AnomalySettings, optional
        The tuned values; None: the defaults.
    picks : pandas.DataFrame, optional
        :func:`processing.anomalies.pick_anomalies` of this grid with these settings,
        when already made.
    progress : None, bool or callable
        None silent, True a ``tqdm.auto`` bar counting the groups fitted, or
        ``progress(fraction, message)`` (conventions), its message the groups fitted.
    workers : int, optional
        Groups fitted at once, in threads (None: every core; 1: one after another).
    scheduler : None, str or distributed.Client
        ``"tcp://HOST:PORT"``: the groups are fitted on that ``dask.distributed`` cluster.
        Where and how many at once change nothing in the fits (each sweep is a parallel
        map of self-seeded tasks, :func:`processing.anomalies.backfit_channel`).

    Returns
    -------
    AnomalyFits
        Its rows' ``meta`` also has ``anomaly_id`` (the pick nearest the fit),
        ``offset`` (m from that pick) and ``reliable`` (coherence at least
        ``settings.min_coherence`` and converged).
    """
    settings = settings_or_default(settings)
    east, north = easting, northing
    ok = np.isfinite(east) & np.isfinite(north) & np.isfinite(clean)
    if picks is None:
        picks = pick_anomalies(kind, channel, grid, noise, settings=settings)
    found = picks
    radius = settings.window_radius(kind)
    # the groups to fit: every group each sweep, then each residual round's once (an estimate
    # until those rounds have picked: each is counted as large as the first)
    n_groups = int(found.group_id.nunique()) if len(found) else 0
    planned = [n_groups * (settings.sweeps + settings.residual_rounds), 0]
    report = as_progress(
        progress, desc=f"fitting {channel} groups", total=max(planned[0], 1), unit="group"
    )

    def tick():
        planned[1] += 1
        done, total = planned[1], max(planned)
        report(0.99 * done / max(total, 1), f"{channel}: {done} of {total} groups fitted")

    report(0.0, f"fitting {len(found)} {channel} anomalies in {n_groups} groups")
    fit_kwargs = {"bounds": {"depth": settings.depth_bounds}}
    if kind == "mag":
        fit_kwargs.update(field_inclination=field_inclination, field_declination=field_declination)
    sd = np.full(clean.shape, np.nan)
    sd[ok] = data_errors(grid, east[ok], north[ok], noise, settings.position_error(kind))
    tree = FixTree(east, north, ok)  # the one k-d tree of this channel's usable data
    state = ((), 0.0)
    with GroupMap(workers, scheduler) as groups:
        for round_ in range(1 + settings.residual_rounds):
            state = backfit_channel(
                kind,
                east,
                north,
                height,
                clean,
                found,
                radius=radius,
                noise=noise,
                sd=sd,
                fit_kwargs=fit_kwargs,
                sweeps=settings.sweeps if round_ == 0 else 1,
                settings=settings,
                line=line,
                running_level=running_level,
                start=state,
                groups=groups,
                tree=tree,
                tick=tick,
            )
            if round_ == settings.residual_rounds:
                break
            # anomalies the fits leave unexplained: unresolved neighbours, missed picks
            index = tree.usable
            residual = clean[index] - state[1][index]
            residual -= model_near(state[0], east, north, height, index, settings.model_reach, tree)
            # in units of each datum's error: position-error misfits are not targets
            zg = make_grid(east[index], north[index], residual / sd[index], spacing=grid.spacing)
            more = pick(
                zg, kind=kind, noise=1.0, n_sigma=settings.n_sigma, **settings.pick_options(kind)
            )
            if more.empty:
                break
            more["anomaly_id"] += int(found.anomaly_id.max()) + 1 if len(found) else 0
            more["group_id"] = join_picks(found, more, settings.group_distance * radius)
            found = pd.concat([found, more[found.columns.intersection(more.columns)]])
            found = found.reset_index(drop=True)
            # the rounds left fit as many groups as this one
            rounds_left = settings.residual_rounds - round_
            planned[0] = planned[1] + rounds_left * int(found.group_id.nunique())
    points = found[["easting", "northing"]].to_numpy(float)
    physical = physical_fits(state[0], height, noise, settings)
    kept = dedupe(physical, height, settings.dedupe_distance)
    if settings.refits_close(kind):
        kept = refit_close(
            kind,
            east,
            north,
            height,
            clean,
            state[1],
            kept,
            radius=radius,
            sd=sd,
            fit_kwargs=fit_kwargs,
            settings=settings,
            tree=tree,
        )
        kept = physical_fits(kept, height, noise, settings)
    nearest = [nearest_point(points, fit) for fit in kept]
    groups = found.group_id.to_numpy(int)[nearest] if kept else np.zeros(0, int)
    rows = []
    for fit, pick_index, group in zip(kept, nearest, groups, strict=True):
        meta = {
            "kind": kind,
            "channel": channel,
            "anomaly_id": int(found.anomaly_id.iloc[pick_index]),
            "group_id": int(group),
            "offset": float(distances_to(points[pick_index : pick_index + 1], fit)[0]),
            "reliable": bool(fit.coherence >= settings.min_coherence and fit.converged),
        }
        rows.append((meta, fit, int(np.sum(groups == group))))
    report.close(f"{channel}: {planned[1]} groups fitted")
    return AnomalyFits(found, rows, np.asarray(state[1], float), radius, sd)
