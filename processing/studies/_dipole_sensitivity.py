"""The report's sensitivity of dipole fits to GPS error as a tidy table (section 4.1).

:func:`dipole_sensitivity` reproduces Figs. 9-10: noise-free data of the targets of
:data:`TABLE_1` on a perfect survey grid, positions perturbed with GPS error, the data
interpolated back to the grid and fitted. Each (model, simulation, variance) is an
independent, seeded :class:`SensitivityTask`; :func:`run_sensitivity_task` runs one and
is a pure function of the task, so that tasks can be shipped to any scheduler.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .._validation import check_realizations
from ..io import write_csv_tables
from ..workflow import map_tasks
from ._common import float_key

__all__ = [
    "TABLE_1",
    "SENSITIVITY_VARIANCES",
    "SensitivityTask",
    "SensitivityStudy",
    "run_sensitivity_task",
    "dipole_sensitivity",
]

#: The report's Table 1 as it prints it: (m1, m2, θ, φ_m, depth in m), θ the axis's angle
#: from the upward vertical and φ_m its azimuth counter-clockwise from east (degrees).
#: :func:`report_axis` turns (θ, φ_m) into our axis_inclination and axis_azimuth.
TABLE_1 = (
    (10.0, 20.0, 90.0, 90.0, 0.75),
    (10.0, 50.0, 0.0, 0.0, 0.75),
    (10.0, 50.0, 0.0, 90.0, 0.75),
    (10.0, 50.0, 90.0, 0.0, 0.75),
    (10.0, 50.0, 90.0, 90.0, 0.75),
    (10.0, 100.0, 90.0, 90.0, 0.75),
)
#: GPS error variances in total distance (m²) of the sensitivity study (section 4.1).
SENSITIVITY_VARIANCES = (1e-6, 2e-6, 5e-6, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3)
#: The perfect survey grid of section 3.3: 0.05 m down-track, 0.5 m across, over the target.
SENSITIVITY_GRID = {"down_track": 0.05, "cross_track": 0.5, "half_length": 2.5, "passes": 7}
#: Sensor height above the ground (m); the report does not give it (0.4 m, an EM61's coil).
SENSITIVITY_HEIGHT = 0.4
#: Magnetic set-up of the magnetometer simulations: moment magnitude (A·m²) and field.
SENSITIVITY_MAG = {"moment": 1.0, "field_inclination": 65.0, "field_declination": 2.0}


@dataclass(frozen=True)
class SensitivityTask:
    """One (model, simulation, variance) cell of the sensitivity study."""

    model: str
    simulation: int
    variance: float
    realizations: int
    seed: int
    n_starts: int = 10

    def seed_sequence(self):
        """The task's own seed, keyed by model, simulation and variance."""
        return np.random.SeedSequence(
            self.seed,
            spawn_key=(
                ("emi", "mag").index(self.model),
                self.simulation,
                float_key(self.variance),
            ),
        )


def _perfect_grid():
    g = SENSITIVITY_GRID
    half_width = g["cross_track"] * (g["passes"] - 1) / 2
    east = np.linspace(-half_width, half_width, g["passes"])
    north = np.arange(-g["half_length"], g["half_length"] + 1e-9, g["down_track"])
    return np.meshgrid(east, north)


def report_axis(theta, phi_m):
    """(axis_inclination, axis_azimuth) in degrees of the report's (θ, φ_m) in degrees.

    The one place where the study's Table 1 meets the dipole models:
    axis_inclination = θ − 90° (below the horizontal, positive down) and
    axis_azimuth = (90° − φ_m) mod 360° (clockwise from grid north), as in
    ``docs/conventions.md`` ("The report's angles").

    Examples
    --------
    >>> report_axis(90.0, 90.0), report_axis(0.0, 0.0)
    ((0.0, 0.0), (-90.0, 90.0))
    """
    return float(theta) - 90.0, (90.0 - float(phi_m)) % 360.0


def _angle_error(estimate, truth, period):
    """Signed smallest difference of two angles (degrees) modulo ``period``."""
    return (estimate - truth + period / 2) % period - period / 2


def run_sensitivity_task(task):
    """Perturb the positions, interpolate back to the perfect grid, fit, score.

    Returns
    -------
    dict
        ``errors``: DataFrame of per-realization parameter errors of the kept fits,
        ``n_kept`` and ``n_dropped``.
    """
    from scipy.interpolate import griddata

    from ..dipoles import emi_response, fit_emi, fit_mag, mag_anomaly_induced

    m1, m2, theta, phi_m, depth = TABLE_1[task.simulation - 1]
    inclination, azimuth = report_axis(theta, phi_m)
    vertical = abs(inclination) == 90.0
    east, north = _perfect_grid()
    h = SENSITIVITY_HEIGHT
    if task.model == "emi":
        data = emi_response(
            east,
            north,
            h,
            target_easting=0.0,
            target_northing=0.0,
            depth=depth,
            m1=m1,
            m2=m2,
            axis_inclination=inclination,
            axis_azimuth=azimuth,
        )
    else:
        data = mag_anomaly_induced(
            east,
            north,
            h,
            target_easting=0.0,
            target_northing=0.0,
            depth=depth,
            axis_inclination=inclination,
            axis_azimuth=azimuth,
            amplitude=SENSITIVITY_MAG["moment"],
            field_inclination=SENSITIVITY_MAG["field_inclination"],
            field_declination=SENSITIVITY_MAG["field_declination"],
        )
    rng = np.random.default_rng(task.seed_sequence())
    # the variance is in total distance: each axis takes half of it
    sd = np.sqrt(task.variance / 2)
    rows, fits = [], []
    for r in range(task.realizations):
        pe = east + sd * rng.standard_normal(east.shape)
        pn = north + sd * rng.standard_normal(north.shape)
        # the data are taken to have been measured at the perturbed points
        back = griddata((pe.ravel(), pn.ravel()), data.ravel(), (east, north), method="linear")
        ok = np.isfinite(back)
        kwargs = dict(n_starts=task.n_starts, seed=r, fixed_location=(0.0, 0.0))
        if task.model == "emi":
            fit = fit_emi(east[ok], north[ok], h, back[ok], **kwargs)
            p = fit.parameters
            errors = {
                "m1": p["m1"] - m1,
                "m2": p["m2"] - m2,
                # (I, A) and (−I, A + 180) are one axis: compare on the canonical range
                "axis_inclination": _angle_error(p["axis_inclination"], inclination, 180.0)
                if not vertical
                else 90.0 - abs(p["axis_inclination"]),
                "axis_azimuth": _angle_error(p["axis_azimuth"], azimuth, 180.0),
                "depth": p["depth"] - depth,
            }
        else:
            fit = fit_mag(
                east[ok],
                north[ok],
                h,
                back[ok],
                field_inclination=SENSITIVITY_MAG["field_inclination"],
                field_declination=SENSITIVITY_MAG["field_declination"],
                **kwargs,
            )
            p = fit.parameters
            errors = {
                "axis_inclination": _angle_error(p["axis_inclination"], inclination, 360.0),
                "axis_azimuth": 0.0
                if vertical
                else _angle_error(p["axis_azimuth"], azimuth, 360.0),
                "depth": p["depth"] - depth,
            }
        fits.append(fit)
        rows.append({"realization": r, "misfit": fit.misfit, "converged": fit.converged, **errors})
    table = pd.DataFrame(rows)
    # a fit that did not reach the global minimum: not converged, or a misfit far above the
    # others' (the data are noise-free, so the misfit only reflects the position errors)
    typical = np.median(table["misfit"])
    kept = table["converged"] & (table["misfit"] <= 10 * typical + 1e-12)
    return {"errors": table[kept], "n_kept": int(kept.sum()), "n_dropped": int((~kept).sum())}


@dataclass
class SensitivityStudy:
    """Results of :func:`dipole_sensitivity`.

    Attributes
    ----------
    table : pandas.DataFrame
        Tidy: ``model``, ``simulation``, ``variance`` (m², total distance),
        ``parameter``, ``rms_error`` (mV·m⁶, degrees or m), ``n_kept``.
    parameters : dict
    """

    table: pd.DataFrame
    parameters: dict = field(default_factory=dict)

    def to_csv(self, path, *, overwrite=True):
        """Write the table (``overwrite``: whether an existing file may be replaced).

        Returns
        -------
        list of Path
            The file written.
        """
        return write_csv_tables([(self.table, path)], overwrite=overwrite)


def dipole_sensitivity(
    *,
    realizations=100,
    seed=0,
    variances=SENSITIVITY_VARIANCES,
    simulations=None,
    n_starts=10,
    scheduler=None,
    progress=True,
):
    """The report's sensitivity of dipole fits to GPS error (section 4.1, Figs. 9-10).

    Noise-free data of Table 1's targets on the perfect grid (0.05 m down-track,
    0.5 m across, a pass over the target), positions perturbed with GPS error of
    the given variance in total distance, the data interpolated back to the
    perfect grid (linear) and fitted with ``n_starts`` random starts, the target
    location held at its known centre as in the report. Fits that miss the
    global minimum are dropped and counted.

    Parameters
    ----------
    realizations : int
        Perturbations per (model, simulation, variance).
    seed : int
        Root seed.
    variances : sequence of float
        GPS error variances in total distance (m²).
    simulations : dict, optional
        ``{"emi": [1..6], "mag": [1..4]}``; default all of Table 1 for EMI and
        simulations 1-4 for the magnetometer, as in the report.
    n_starts : int
        Random starts per fit.
    scheduler, progress
        As for :func:`gps_filter_study`.

    Returns
    -------
    SensitivityStudy

    Examples
    --------
    >>> s = dipole_sensitivity(realizations=2, variances=[1e-4], simulations={"emi": [1]},
    ...                        n_starts=2, progress=False)
    >>> sorted(s.table["parameter"])
    ['axis_azimuth', 'axis_inclination', 'depth', 'm1', 'm2']
    """
    check_realizations(realizations)
    sims = simulations or {"emi": [1, 2, 3, 4, 5, 6], "mag": [1, 2, 3, 4]}
    tasks = [
        SensitivityTask(model, int(sim), float(v), int(realizations), int(seed), int(n_starts))
        for model, numbers in sims.items()
        for sim in numbers
        for v in variances
    ]
    results = map_tasks(run_sensitivity_task, tasks, scheduler, progress, desc="dipole sensitivity")
    rows = []
    for task, res in zip(tasks, results, strict=True):
        errors = res["errors"].drop(columns=["realization", "misfit", "converged"])
        for parameter in errors.columns:
            e = errors[parameter].to_numpy(float)
            rows.append(
                {
                    "model": task.model,
                    "simulation": task.simulation,
                    "variance": task.variance,
                    "parameter": parameter,
                    "rms_error": float(np.sqrt(np.mean(e**2))) if e.size else np.nan,
                    "n_kept": res["n_kept"],
                }
            )
    params = {
        "realizations": realizations,
        "seed": seed,
        "variances": list(map(float, variances)),
        "simulations": {k: list(v) for k, v in sims.items()},
        "n_starts": n_starts,
        "grid": SENSITIVITY_GRID,
        "sensor_height": SENSITIVITY_HEIGHT,
        "magnetic": SENSITIVITY_MAG,
    }
    return SensitivityStudy(pd.DataFrame(rows), params)
