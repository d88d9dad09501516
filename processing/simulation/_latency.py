"""Receiver latency injected into a simulated survey, for tests and studies.

A late receiver writes with the reading at time t the fix of t − lag: this module
rewrites a :class:`processing.simulation.SimulatedSurvey`'s logged positions so, keeping
its GPS errors, its readings and its truth. The sign of the lag: ``docs/conventions.md``
("Time").
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import interpolate

from .._validation import check_number
from ..errors import SurveyError

__all__ = ["inject_latency"]

# The error-free position the logged fix is made of, per simulation kind: the antenna of the
# realistic survey, the path itself for the idealized ones.
_TRACKS = (
    ("antenna_easting", "antenna_northing", "antenna_upward"),
    ("true_easting", "true_northing", None),
)


def inject_latency(simulated, lag):
    """The survey a receiver ``lag`` seconds late would have logged.

    Each row's logged position becomes the error-free track (the antenna of a realistic
    survey, the path of an idealized one) at t − lag, interpolated by a cubic spline
    over time, plus the row's own GPS error (logged minus error-free position), so the
    noise is that of the original survey. The elevation is shifted the same way. The
    readings (sensor channels, attitude, time, line) and the truth are kept: they belong
    to the reading's instant t. Before the first fix the track is extrapolated.

    Parameters
    ----------
    simulated : SimulatedSurvey
        A survey from :func:`processing.simulation.realistic_survey` or
        :func:`processing.simulation.idealized_survey`.
    lag : float
        Receiver latency (s): positive when the receiver reports late.

    Returns
    -------
    SimulatedSurvey
        A copy whose ``data`` carries the late positions, and whose ``parameters``
        record ``latency_s``.

    Examples
    --------
    >>> from processing.simulation import realistic_survey
    >>> sim = realistic_survey(sigma2=0.0, seed=1)
    >>> late = inject_latency(sim, 0.2)  # 0.5 m/s along pass 1 (east): 0.1 m behind
    >>> float((sim.data.easting - late.data.easting)[10:20].mean().round(2))
    0.1
    """
    lag = check_number(
        "lag", lag, low=-5.0, high=5.0, unit=" s", fix="pass the latency in seconds, e.g. 0.2"
    )
    data, truth = simulated.data, simulated.truth
    if "time" not in data:
        raise SurveyError(
            "the simulated survey has no time column to shift",
            column="time",
            fix="simulate a time-triggered survey (every simulation here logs time)",
        )
    names = next((c for c in _TRACKS if c[0] in truth and c[1] in truth), None)
    if names is None:
        raise SurveyError(
            "the simulated survey's truth holds no error-free track",
            fix="pass a survey made by realistic_survey or idealized_survey",
        )
    t = data["time"].to_numpy(float)
    order = np.argsort(t, kind="stable")
    late = data.copy()
    pairs = [("easting", names[0]), ("northing", names[1])]
    if names[2] is not None and "elevation" in data:
        pairs.append(("elevation", names[2]))
    for logged, clean in pairs:
        track = truth[clean].to_numpy(float)
        error = data[logged].to_numpy(float) - track
        spline = interpolate.CubicSpline(t[order], track[order], extrapolate=True)
        late[logged] = spline(t - lag) + error
    parameters = {**simulated.parameters, "latency_s": lag}
    return dataclasses.replace(simulated, data=late, parameters=parameters)
