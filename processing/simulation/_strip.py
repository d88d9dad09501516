"""A simulated EM61-MK2 instrument verification strip, as a 3-sensor towed array logs it.

Modelled on the real ``S1GSV0125.csv`` (``tests/data/real_surveys/em61mk2_array_export``):
the array (three sensors 0.6 m apart) is driven out along the strip, round a teardrop
turn and back over it, reading every ~0.1 m; small seed items lie 0.15 m deep about 3 m
apart, vertical, inline or crossline; each sensor's background has a level of its own
and drifts along its line; the noise is white and correlated; the positions are a few
centimetres off. The export has DAT61MK2's layout: ``Line,X,Y,Ch1..Ch4``, line names
ending in the sensor's ``_01``..``_03``. Lengths in metres, readings in mV,
polarisabilities in mV·m⁶, angles in degrees (``docs/conventions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.signal import lfilter

from ..dipoles import emi_response

__all__ = ["ARRAY_SENSORS", "STRIP_HEIGHT", "VerificationStrip", "verification_strip"]

ARRAY_SENSORS = {"01": 0.0, "02": 0.6, "03": -0.6}  # m left of the array's centre
STRIP_HEIGHT = 0.42  # m, the coils above the ground (issue 16's --emi-height)
_GATE_DECAY = (1.0, 0.55, 0.28, 0.11)  # Ch1..Ch4 of a small steel item, relative to Ch1


@dataclass(frozen=True)
class VerificationStrip:
    """A simulated strip export and its seed items.

    Attributes
    ----------
    data : pandas.DataFrame
        The export: ``Line``, ``X``, ``Y`` (m), ``Ch1``..``Ch4`` (mV), one row per reading.
    items : pandas.DataFrame
        One row per seed: ``easting``, ``northing``, ``depth`` (m), ``m1``, ``m2``
        (mV·m⁶), ``axis_inclination``, ``axis_azimuth`` (degrees), ``orientation``
        (vertical/inline/crossline) and ``pass_distance`` (m, the nearest reading).
    """

    data: pd.DataFrame
    items: pd.DataFrame


def _centre_path(rng, length, step):
    """The array centre's path (m, strip frame) and heading (rad): out, a teardrop turn, back."""
    lead, bend = 3.0, 8.0
    radius = rng.uniform(2.0, 4.0)
    x0 = length + lead + bend
    out_x = np.arange(-lead, x0, step)
    turn = np.arange(0.0, np.pi, step / radius)
    aim = rng.normal(0.0, 0.05)  # the driver's aim on the return
    u = np.arange(0.0, bend, step) / bend
    back_x = np.arange(x0 - bend, -lead, -step)
    xs = np.r_[out_x, x0 + radius * np.sin(turn), x0 - bend * u, back_x]
    ys = np.r_[
        np.zeros(out_x.size),
        -radius + radius * np.cos(turn),
        -2 * radius + (2 * radius + aim) * (1 - np.cos(np.pi * u)) / 2,
        np.full(back_x.size, aim),
    ]
    return xs, ys, np.arctan2(np.gradient(ys), np.gradient(xs))


def _wander(rng, n, sd, rho):
    """AR(1) noise of standard deviation ``sd`` and lag-one correlation ``rho``."""
    white = rng.normal(0.0, sd * np.sqrt(1.0 - rho**2), n)
    return lfilter([1.0], [1.0, -rho], white, zi=[rho * rng.normal(0.0, sd)])[0]


def _drift(rng, n, span):
    """A slowly wandering background (mV) whose range is ``span``."""
    walk = pd.Series(np.cumsum(rng.normal(0.0, 1.0, n)))
    walk = walk.rolling(151, center=True, min_periods=1).mean().to_numpy(copy=True)
    walk -= walk.mean()
    return span * walk / max(float(np.ptp(walk)), 1e-9)


def _items(rng, n_items, length):
    """Seed items in the strip frame (x along, y left of the centre line, m)."""
    x = np.linspace(2.0, length - 2.0, n_items) + rng.uniform(-0.3, 0.3, n_items)
    orientation = rng.choice(["vertical", "inline", "crossline"], n_items)
    inclination = np.where(orientation == "vertical", 90.0, rng.uniform(-10, 10, n_items))
    azimuth = np.where(orientation == "crossline", 0.0, 90.0) + rng.uniform(-10, 10, n_items)
    m2 = rng.uniform(0.4, 1.6, n_items)
    return pd.DataFrame(
        {
            "x": x,
            "y": rng.uniform(-0.9, 0.9, n_items),
            "depth": 0.15,
            "m1": m2 * rng.uniform(0.15, 0.35, n_items),
            "m2": m2,
            "axis_inclination": inclination,
            "strip_azimuth": azimuth,  # degrees from the strip's x axis, clockwise
            "orientation": orientation,
        }
    )


def verification_strip(
    seed=0,
    *,
    n_items=12,
    drift_range=(4.0, 12.0),
    position_sd=0.02,
    noise_sd=(0.2, 0.4),
):
    """Simulate an EM61-MK2 3-sensor array driven over an instrument verification strip.

    Parameters
    ----------
    seed : int
        Random seed: the strip's length (30-40 m), bearing, reading step (0.09-0.12 m),
        turn, items and noise.
    n_items : int
        Seed items, about 3 m apart.
    drift_range : (float, float)
        Bounds (mV) of each sensor's background drift range along its line.
    position_sd : float
        Standard deviation (m) of the positions' slowly varying error, per axis.
    noise_sd : (float, float)
        White and correlated (AR(1), ρ = 0.9) noise standard deviations (mV).

    Returns
    -------
    VerificationStrip

    Examples
    --------
    >>> strip = verification_strip(1)
    >>> sorted(strip.data.Line.unique())
    ['Livs1a_01', 'Livs1a_02', 'Livs1a_03']
    >>> list(strip.data.columns), len(strip.items)
    (['Line', 'X', 'Y', 'Ch1', 'Ch2', 'Ch3', 'Ch4'], 12)
    """
    rng = np.random.default_rng(seed)
    length = rng.uniform(30.0, 40.0)
    xs, ys, heading = _centre_path(rng, length, rng.uniform(0.09, 0.12))
    items = _items(rng, n_items, length)
    bearing = rng.uniform(0.0, 360.0)  # the strip's x axis, degrees clockwise from north
    origin = np.array([rng.uniform(3e5, 7e5), rng.uniform(1e6, 5e6)])
    angle = np.deg2rad(90.0 - bearing)
    c, s = np.cos(angle), np.sin(angle)

    def world(x, y):
        return origin[0] + c * x - s * y, origin[1] + s * x + c * y

    items["easting"], items["northing"] = world(items.x.to_numpy(), items.y.to_numpy())
    items["axis_azimuth"] = (items.strip_azimuth + bearing - 90.0) % 360.0
    nearest = np.full(n_items, np.inf)
    frames = []
    for sensor, left in ARRAY_SENSORS.items():
        east, north = world(xs - left * np.sin(heading), ys + left * np.cos(heading))
        signal = np.zeros(east.size)
        for t in items.itertuples():
            signal += emi_response(
                east,
                north,
                STRIP_HEIGHT,
                target_easting=t.easting,
                target_northing=t.northing,
                depth=t.depth,
                m1=t.m1,
                m2=t.m2,
                axis_inclination=t.axis_inclination,
                axis_azimuth=t.axis_azimuth,
            )
            i = t.Index
            nearest[i] = min(nearest[i], np.hypot(east - t.easting, north - t.northing).min())
        level = rng.uniform(-7.0, -3.0) + _drift(rng, east.size, rng.uniform(*drift_range))
        frame = {
            "Line": f"Livs{seed}a_{sensor}",
            "X": (east + _wander(rng, east.size, position_sd, 0.99)).round(2),
            "Y": (north + _wander(rng, east.size, position_sd, 0.99)).round(2),
        }
        for k, decay in enumerate(_GATE_DECAY, start=1):
            noise = rng.normal(0.0, noise_sd[0], east.size)
            noise += _wander(rng, east.size, noise_sd[1], 0.9)
            frame[f"Ch{k}"] = (decay * (signal + level) + noise).round(2)
        frames.append(pd.DataFrame(frame))
    items["pass_distance"] = nearest
    columns = ["easting", "northing", "depth", "m1", "m2", "axis_inclination", "axis_azimuth"]
    return VerificationStrip(
        pd.concat(frames, ignore_index=True), items[[*columns, "orientation", "pass_distance"]]
    )
