"""Numba kernels of the dipole forward models and their analytic Jacobians.

Plain loops over sensors, one target, SI units, angles in radians (the report's θ from
the upward vertical and φ counter-clockwise from east; the public wrappers of
:mod:`processing.dipoles._forward` convert at the boundary). Each kernel also runs as
plain Python under ``NUMBA_DISABLE_JIT=1`` (``prange`` is then ``range``).

Conventions (axes, depth, units): ``docs/conventions.md``.
"""

from __future__ import annotations

import math
import types

from numba import jit, prange

#: μ0/4π in T·m/A: the kernels work in SI.
MU0_4PI = 1e-7


#: The one conversion at the output, T -> nT, folded into the last multiplication.
NT_PER_TESLA = 1e9


def _emi_forward_kernel(easting, northing, upward, te, tn, tu, m1, m2, ax, ay, az, out):
    """EMI response hᵀMh at every sensor into ``out``; returns the count of non-finite values."""
    bad = 0
    dm = m2 - m1
    for i in prange(easting.size):
        re = easting[i] - te
        rn = northing[i] - tn
        ru = upward[i] - tu
        inv_r2 = 1.0 / (re * re + rn * rn + ru * ru)
        inv_r3 = inv_r2 * math.sqrt(inv_r2)
        c = 3.0 * ru * inv_r2
        he = c * re * inv_r3
        hn = c * rn * inv_r3
        hu = (c * ru - 1.0) * inv_r3
        ah = ax * he + ay * hn + az * hu
        value = m1 * (he * he + hn * hn + hu * hu) + dm * ah * ah
        out[i] = value
        if not math.isfinite(value):
            bad += 1
    return bad


def _mag_forward_kernel(easting, northing, upward, te, tn, tu, me, mn, mu, fe, fn, fu, out):
    """Total-field anomaly (nT) at every sensor into ``out``; returns the non-finite count.

    One fused pass: the field is projected on the main-field direction while the
    distance terms are in registers, instead of storing three components and
    projecting them afterwards.
    """
    bad = 0
    mf = me * fe + mn * fn + mu * fu
    for i in prange(easting.size):
        re = easting[i] - te
        rn = northing[i] - tn
        ru = upward[i] - tu
        inv_r2 = 1.0 / (re * re + rn * rn + ru * ru)
        inv_r3 = inv_r2 * math.sqrt(inv_r2)
        mr = me * re + mn * rn + mu * ru
        fr = fe * re + fn * rn + fu * ru
        tesla = MU0_4PI * inv_r3 * (3.0 * mr * fr * inv_r2 - mf)
        value = tesla * NT_PER_TESLA
        out[i] = value
        if not math.isfinite(value):
            bad += 1
    return bad


def _emi_jacobian_kernel(easting, northing, upward, params, value, jac, column):
    """Add one EMI dipole's response to ``value`` and write its 7 Jacobian columns.

    ``params`` is (target_easting, target_northing, depth, m1, m2, θ, φ) with the
    angles in radians; the columns go to ``jac[:, column:column + 7]``.
    """
    te, tn, depth, m1, m2, theta, phi = (
        params[0],
        params[1],
        params[2],
        params[3],
        params[4],
        params[5],
        params[6],
    )
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(phi), math.cos(phi)
    ax, ay, az = st * cp, st * sp, ct
    # da/dθ and da/dφ
    tx, ty, tz = ct * cp, ct * sp, -st
    px, py = -st * sp, st * cp
    dm = m2 - m1
    for i in range(easting.size):
        re = easting[i] - te
        rn = northing[i] - tn
        ru = upward[i] + depth
        inv_r2 = 1.0 / (re * re + rn * rn + ru * ru)
        inv_r3 = inv_r2 * math.sqrt(inv_r2)
        inv_r5 = inv_r3 * inv_r2
        inv_r7 = inv_r5 * inv_r2
        c = 3.0 * ru * inv_r2
        he = c * re * inv_r3
        hn = c * rn * inv_r3
        hu = (c * ru - 1.0) * inv_r3
        hh = he * he + hn * hn + hu * hu
        ah = ax * he + ay * hn + az * hu
        value[i] += m1 * hh + dm * ah * ah
        # dV/dr = 2 (Mh)ᵀ dh/dr with g = Mh
        ge = m1 * he + dm * ah * ax
        gn = m1 * hn + dm * ah * ay
        gu = m1 * hu + dm * ah * az
        gr = ge * re + gn * rn + gu * ru
        common = 15.0 * gr * ru * inv_r7
        d_re = 2.0 * (3.0 * (ge * ru + gu * re) * inv_r5 - common * re)
        d_rn = 2.0 * (3.0 * (gn * ru + gu * rn) * inv_r5 - common * rn)
        d_ru = 2.0 * (3.0 * (2.0 * gu * ru + gr) * inv_r5 - common * ru)
        # r = sensor - target, target upward = -depth
        jac[i, column] = -d_re
        jac[i, column + 1] = -d_rn
        jac[i, column + 2] = d_ru
        jac[i, column + 3] = hh - ah * ah
        jac[i, column + 4] = ah * ah
        jac[i, column + 5] = 2.0 * dm * ah * (tx * he + ty * hn + tz * hu)
        jac[i, column + 6] = 2.0 * dm * ah * (px * he + py * hn)


def _mag_jacobian_kernel(easting, northing, upward, params, direction, value, jac, column):
    """Add one magnetic dipole's anomaly (nT) to ``value`` and write its 6 Jacobian columns.

    ``params`` is (target_easting, target_northing, depth, moment_e, moment_n,
    moment_u); ``direction`` is the unit vector of the main field (east, north, up).
    """
    te, tn, depth = params[0], params[1], params[2]
    me, mn, mu = params[3], params[4], params[5]
    fe, fn, fu = direction[0], direction[1], direction[2]
    mf = me * fe + mn * fn + mu * fu
    scale = MU0_4PI * NT_PER_TESLA
    for i in range(easting.size):
        re = easting[i] - te
        rn = northing[i] - tn
        ru = upward[i] + depth
        inv_r2 = 1.0 / (re * re + rn * rn + ru * ru)
        inv_r3 = inv_r2 * math.sqrt(inv_r2)
        inv_r5 = inv_r3 * inv_r2
        mr = me * re + mn * rn + mu * ru
        fr = fe * re + fn * rn + fu * ru
        value[i] += scale * (3.0 * mr * fr * inv_r5 - mf * inv_r3)
        common = 15.0 * mr * fr * inv_r5 * inv_r2 - 3.0 * mf * inv_r5
        d_re = scale * (3.0 * (me * fr + fe * mr) * inv_r5 - common * re)
        d_rn = scale * (3.0 * (mn * fr + fn * mr) * inv_r5 - common * rn)
        d_ru = scale * (3.0 * (mu * fr + fu * mr) * inv_r5 - common * ru)
        jac[i, column] = -d_re
        jac[i, column + 1] = -d_rn
        jac[i, column + 2] = d_ru
        # linear in the moment: the field kernel projected on the main field
        jac[i, column + 3] = scale * (3.0 * fr * re * inv_r5 - fe * inv_r3)
        jac[i, column + 4] = scale * (3.0 * fr * rn * inv_r5 - fn * inv_r3)
        jac[i, column + 5] = scale * (3.0 * fr * ru * inv_r5 - fu * inv_r3)


def _renamed(kernel, suffix):
    """A copy of ``kernel`` under another name, for a second compilation of it.

    numba's on-disk cache keys a function by its name, line, bytecode and signature,
    not by the options it was compiled with: a serial and a ``parallel=True``
    compilation of one function share a cache entry, and whichever was compiled first
    is loaded for both (the "parallel" forward models ran on one thread).
    """
    copy = types.FunctionType(
        kernel.__code__, kernel.__globals__, kernel.__name__ + suffix, kernel.__defaults__
    )
    copy.__qualname__ = kernel.__qualname__ + suffix
    copy.__doc__ = kernel.__doc__
    return copy


emi_forward_serial = jit(nopython=True, error_model="numpy", cache=True)(_emi_forward_kernel)


emi_forward_parallel = jit(nopython=True, parallel=True, error_model="numpy", cache=True)(
    _renamed(_emi_forward_kernel, "_parallel")
)


mag_forward_serial = jit(nopython=True, error_model="numpy", cache=True)(_mag_forward_kernel)


mag_forward_parallel = jit(nopython=True, parallel=True, error_model="numpy", cache=True)(
    _renamed(_mag_forward_kernel, "_parallel")
)


emi_jacobian_jit = jit(nopython=True, error_model="numpy", cache=True)(_emi_jacobian_kernel)


mag_jacobian_jit = jit(nopython=True, error_model="numpy", cache=True)(_mag_jacobian_kernel)
