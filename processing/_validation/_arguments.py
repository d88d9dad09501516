"""Generic argument checks of the library's functions: numbers, counts, options, arrays, rotations.

The checks every subpackage shares, in one place instead of a copy per module (the options
of a whole run, as the command spells them, are checked in ``_commands``). Each returns the
checked value, or raises a :class:`processing.errors.SurveyError` subclass whose message
names the parameter and the value, the rule and the fix.
"""

from __future__ import annotations

import numpy as np

from ..errors import ValueRangeError

__all__ = [
    "check_count",
    "check_float_array",
    "check_log_probabilities",
    "check_noise",
    "check_number",
    "check_option",
    "check_positive",
    "check_probability",
    "check_realizations",
    "check_rotations",
]


def check_number(name, value, *, low=None, high=None, low_open=False, unit="", fix=None):
    """A finite number, optionally with bounds, as a float.

    Parameters
    ----------
    name : str
        The parameter, for the message.
    value : object
        What was given; a bool is not a number here.
    low, high : float, optional
        Bounds: ``value >= low`` (``> low`` with ``low_open``) and ``value <= high``.
    low_open : bool
        Whether ``low`` itself is refused.
    unit : str
        Unit for the message, with its leading space (``" m"``).
    fix : str, optional
        The fix the message suggests.

    Returns
    -------
    float

    Raises
    ------
    processing.errors.ValueRangeError

    Examples
    --------
    >>> check_number("step", "0.05", low=0, low_open=True)
    0.05
    >>> check_number("step", -1, low=0, low_open=True, unit=" m")
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: step must be finite and > 0 m, got -1. \
Fix: pass a valid step.
    >>> check_number("axis_inclination", 100, low=-90.0, high=90.0, unit=" deg")
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: axis_inclination must lie in [-90.0, 90.0] deg, got 100. \
Fix: pass axis_inclination within [-90.0, 90.0].
    """
    try:
        if isinstance(value, bool):
            raise TypeError("a bool is not a number")
        number = float(value)
    except (TypeError, ValueError):
        raise ValueRangeError(
            f"{name} must be a number{unit}, got {value!r}", fix=fix or f"pass a number for {name}"
        ) from None
    bad = not np.isfinite(number)
    if low is not None:
        bad |= number <= low if low_open else number < low
    if high is not None:
        bad |= number > high
    if not bad:
        return number
    if low is not None and high is not None:
        # both bounds: the interval reads best
        interval = f"{'(' if low_open else '['}{low}, {high}]"
        raise ValueRangeError(
            f"{name} must lie in {interval}{unit}, got {value!r}",
            fix=fix or f"pass {name} within {interval}",
        )
    rule = [] if low is None else [f"{'>' if low_open else '>='} {low}"]
    rule += [] if high is None else [f"<= {high}"]
    raise ValueRangeError(
        f"{name} must be finite{' and ' if rule else ''}{' and '.join(rule)}{unit}, got {value!r}",
        fix=fix or f"pass a valid {name}",
    )


def check_noise(noise, shape):
    """Noise (one standard deviation per datum, the data's unit) broadcast to ``shape``, flat.

    Raises a ValueRangeError unless every value is positive and finite, or when
    ``noise`` does not broadcast to ``shape``.

    Examples
    --------
    >>> check_noise(0.5, (2, 2)).tolist()
    [0.5, 0.5, 0.5, 0.5]
    """
    try:
        noise = np.broadcast_to(np.asarray(noise, dtype=np.float64), shape).ravel()
    except (TypeError, ValueError):
        raise ValueRangeError(
            f"noise must be one number or one per datum ({shape}), got {np.shape(noise)}",
            column="noise",
            fix="pass the standard deviation of each datum, or None",
        ) from None
    if not np.all(np.isfinite(noise) & (noise > 0)):
        raise ValueRangeError(
            "noise must be positive and finite (data units)",
            column="noise",
            fix="pass the standard deviation of each datum, or None",
        )
    return noise


def check_positive(name, value, *, allow_none=False, fix=None):
    """A finite number > 0 as a float (or None, when ``allow_none``).

    Examples
    --------
    >>> check_positive("sigma", 0.01), check_positive("sigma", None, allow_none=True)
    (0.01, None)
    >>> check_positive("sigma", 0)
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: sigma must be finite and > 0, got 0. \
Fix: pass e.g. sigma=0.05.
    """
    if value is None and allow_none:
        return None
    return check_number(name, value, low=0, low_open=True, fix=fix or f"pass e.g. {name}=0.05")


def check_probability(name, value):
    """A probability strictly between 0 and 1, as a float.

    Examples
    --------
    >>> check_probability("p_stay", 0.98)
    0.98
    >>> check_probability("p_stay", 1)
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: p_stay must be a probability strictly between 0 and 1, \
got 1. Fix: pass e.g. p_stay=0.9.
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if isinstance(value, bool) or not 0 < number < 1:
        raise ValueRangeError(
            f"{name} must be a probability strictly between 0 and 1, got {value!r}",
            fix=f"pass e.g. {name}=0.9",
        )
    return number


def check_count(name, value, minimum=0, *, parity=None, why="", fix=None):
    """A whole number >= ``minimum`` (optionally odd or even), as an int.

    Parameters
    ----------
    name : str
        The parameter, for the message.
    value : object
        What was given; a bool or a float is not a whole number here.
    minimum : int
        Smallest value allowed.
    parity : {None, "odd", "even"}
        Whether the number must be odd or even.
    why : str
        The reason for the parity, appended to its rule (e.g. ``" (k+1 taps, centred)"``).
    fix : str, optional
        The fix the message suggests for a value that is not a whole number >= ``minimum``.

    Returns
    -------
    int

    Raises
    ------
    processing.errors.ValueRangeError

    Examples
    --------
    >>> check_count("n", 5, 3)
    5
    >>> check_count("order", 5, 0, parity="even")
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: order must be even, got 5. Fix: use 4 or 6.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        example = max(minimum, 2)
        if parity is not None and example % 2 != (parity == "odd"):
            example += 1
        raise ValueRangeError(
            f"{name} must be a whole number >= {minimum}, got {value!r}",
            fix=fix or f"pass e.g. {name}={example}",
        )
    if parity is not None and value % 2 != (parity == "odd"):
        raise ValueRangeError(
            f"{name} must be {parity}{why}, got {value}", fix=f"use {value - 1} or {value + 1}"
        )
    return int(value)


def check_realizations(realizations, minimum=1):
    """A whole number of Monte Carlo realizations, at least ``minimum``, as an int.

    Examples
    --------
    >>> check_realizations(100)
    100
    >>> check_realizations(1, minimum=2)
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: realizations must be >= 2 (a standard error needs two), \
got 1. Fix: pass e.g. realizations=100.
    """
    fix = "pass e.g. realizations=100"
    if isinstance(realizations, (int, np.integer)) and not isinstance(realizations, bool):
        if realizations < minimum:
            why = " (a standard error needs two)" if minimum == 2 else ""
            raise ValueRangeError(
                f"realizations must be >= {minimum}{why}, got {realizations}", fix=fix
            )
    return check_count("realizations", realizations, minimum, fix=fix)


def check_option(name, value, valid):
    """One of the ``valid`` options (a module constant such as ``WINDOWS``), unchanged.

    Examples
    --------
    >>> check_option("kind", "emi", ("emi", "mag"))
    'emi'
    >>> check_option("idealized path", "spiral", ("line", "arc-1/8"))
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: unknown idealized path 'spiral': idealized path must be one \
of 'line', 'arc-1/8'. Fix: choose one of line, arc-1/8.
    """
    if value not in valid:
        raise ValueRangeError(
            f"unknown {name} {value!r}: {name} must be one of {', '.join(map(repr, valid))}",
            fix=f"choose one of {', '.join(map(str, valid))}",
        )
    return value


def check_float_array(name, values, *, ndim=1, finite=True):
    """An array of floats, of ``ndim`` dimensions (any with None), finite unless told.

    Examples
    --------
    >>> check_float_array("easting", [1, 2]).tolist()
    [1.0, 2.0]
    >>> check_float_array("easting", [1.0, float("nan")])
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: easting holds a non-finite value (NaN or infinity) at \
index 1. Fix: drop the rows without a valid value first.
    """
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueRangeError(
            f"{name} must be numbers", fix=f"pass {name} as a numeric array"
        ) from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueRangeError(
            f"{name} must be a {ndim}-D array, got shape {arr.shape}",
            fix=f"pass one value of {name} per fix",
        )
    if finite and not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr.reshape(-1)))[0])
        raise ValueRangeError(
            f"{name} holds a non-finite value (NaN or infinity) at index {bad}",
            fix="drop the rows without a valid value first",
        )
    return arr


def check_log_probabilities(name, value, ndim):
    """A C-contiguous float array of ``ndim`` dimensions of log-probabilities (finite or -inf).

    Examples
    --------
    >>> check_log_probabilities("log_start", [0.0, float("-inf")], 1).tolist()
    [0.0, -inf]
    >>> check_log_probabilities("log_start", [0.0, float("nan")], 1)
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: log_start holds NaN at index (1,). Fix: use -inf for \
impossible events; NaN is not a log-probability.
    """
    try:
        array = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueRangeError(
            f"{name} must be an array of numbers ({exc})", fix=f"pass {name} as a float array"
        ) from None
    if array.ndim != ndim:
        raise ValueRangeError(
            f"{name} must be {ndim}-D, got shape {array.shape}",
            fix="see the shapes in the docstring",
        )
    if np.isnan(array).any():
        raise ValueRangeError(
            f"{name} holds NaN at index {tuple(int(i) for i in np.argwhere(np.isnan(array))[0])}",
            fix="use -inf for impossible events; NaN is not a log-probability",
        )
    if np.isposinf(array).any():
        raise ValueRangeError(
            f"{name} holds +inf at index "
            f"{tuple(int(i) for i in np.argwhere(np.isposinf(array))[0])}",
            fix="log-probabilities must be finite or -inf",
        )
    return array


def check_rotations(name, rotations, *, min_len=1):
    """A stack of at least ``min_len`` scipy rotations (a single one becomes a stack of one).

    Examples
    --------
    >>> from scipy.spatial.transform import Rotation
    >>> len(check_rotations("attitude", Rotation.identity()))
    1
    >>> check_rotations("attitude", [0.0, 0.0, 0.0])
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: attitude must be a scipy.spatial.transform.Rotation, got \
list. Fix: build it with attitude_from_euler(roll, pitch, heading).
    """
    from scipy.spatial.transform import Rotation

    from ..errors import TooFewFixesError

    if not isinstance(rotations, Rotation):
        raise ValueRangeError(
            f"{name} must be a scipy.spatial.transform.Rotation, got {type(rotations).__name__}",
            fix="build it with attitude_from_euler(roll, pitch, heading)",
        )
    if rotations.single:
        rotations = Rotation.from_quat(rotations.as_quat()[None, :])
    if len(rotations) < min_len:
        raise TooFewFixesError(
            f"{name} holds {len(rotations)} rotation(s); at least {min_len} are needed",
            fix="pass a longer attitude record",
        )
    return rotations
