"""Which fitted dipoles are kept: physical, clearly above noise, one per target.

A fit's position is its ``target_easting``/``target_northing`` (m); lengths in metres,
data in the instrument's unit (``docs/conventions.md``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "dedupe",
    "distances_to",
    "fit_position",
    "is_physical",
    "keep_strong",
    "nearest_point",
    "peak_signal",
    "physical_fits",
]


def fit_position(fit):
    """(easting, northing) of a fit's dipole (m)."""
    return fit.parameters["target_easting"], fit.parameters["target_northing"]


def distances_to(points, fit):
    """Distances (m) from a fit's position to points (rows of easting, northing)."""
    return np.hypot(*(np.asarray(points, float) - np.array(fit_position(fit))).T)


def nearest_point(points, fit):
    """Index of the point (rows of easting, northing) nearest a fit's position."""
    return int(np.argmin(distances_to(points, fit)))


def is_physical(fit, depth_bounds, *, shallow=False):
    """Whether a fit is physical: depth off its bounds, position and depth constrained.

    ``depth_bounds`` are the (shallowest, deepest) depths (m) the fit was bounded by;
    with ``shallow``, a fit at the shallowest depth counts as physical too.
    """
    p, sd = fit.parameters, fit.uncertainties
    low, high = depth_bounds
    too_shallow = not shallow and p["depth"] <= low + 0.01 * low
    at_bound = too_shallow or p["depth"] >= high - 0.01 * high
    finite = all(np.isfinite(sd[k]) for k in ("target_easting", "target_northing", "depth"))
    return finite and not at_bound


def physical_fits(fits, height, noise, settings):
    """The physical fits; an EMI one at the shallowest depth is kept when it is a clear target.

    Clear: its :func:`peak_signal` (at ``height`` m) reaches the picking threshold,
    ``settings.n_sigma`` times ``noise``. A strong shallow item that position error or a
    coil's footprint pulls up against the bound is still there to dig; a tiny dipole
    fitting a wiggle at the bound is not. Magnetic fits at the bound are dropped: there a
    shallow dipole is what fits a position error's misfit of a broad anomaly.
    """
    kept = []
    for fit in fits:
        strong = (
            fit.kind == "emi"
            and np.isfinite(noise)
            and peak_signal(fit, height) >= settings.n_sigma * noise
        )
        if is_physical(fit, settings.depth_bounds, shallow=strong):
            kept.append(fit)
    return kept


def keep_strong(fits, east, north, height, noise, settings):
    """The physical fits whose predicted signal somewhere in the window is clearly above noise.

    Physical: :func:`physical_fits`. Clearly: at least ``settings.min_signal`` times
    ``noise`` (data units) at one of the window's data (``east``, ``north`` in m, at
    ``height`` m).
    """
    kept = []
    for fit in physical_fits(fits, height, noise, settings):
        peak = np.max(np.abs(fit.predict(east, north, np.full(east.shape, float(height)))))
        if np.isfinite(noise) and peak < settings.min_signal * noise:
            continue
        kept.append(fit)
    return kept


def peak_signal(fit, height):
    """Largest |predicted datum| (mV or nT) within half a metre of the fit's position."""
    e0, n0 = fit_position(fit)
    de, dn = np.meshgrid(np.linspace(-0.5, 0.5, 5), np.linspace(-0.5, 0.5, 5))
    values = fit.predict(e0 + de.ravel(), n0 + dn.ravel(), np.full(de.size, float(height)))
    return float(np.max(np.abs(values)))


def dedupe(fits, height, distance):
    """Drop fits within ``distance`` (m) of a stronger fit of the same channel.

    Two groups may both fit one target, and a joint fit may put a weak dipole next to
    a strong one to soak up a position-error misfit: the stronger (by
    :func:`peak_signal` at the sensor ``height``, m) is the target. Greedy from the
    strongest; the kept fits stay in their given order.
    """
    order = sorted(range(len(fits)), key=lambda k: -peak_signal(fits[k], height))
    kept = []
    for k in order:
        if all(distances_to([fit_position(fits[j])], fits[k])[0] > distance for j in kept):
            kept.append(k)
    return [fits[k] for k in sorted(kept)]
