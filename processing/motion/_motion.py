"""Cart-motion hidden Markov model of the report (sections 2.2, 3.2): states, Viterbi, segments.

The observable is the step between consecutive fixes. Each hidden state says
which step the cart should make next: forward along the pass, a sub-state of a
detour to the left or right, a sub-state of the half-circle turn to the next
pass, or standing still. :class:`CartMotionHMM` builds that model from the
survey geometry (pass azimuth, step and GPS noise estimated from the data when
not given), decodes a survey and cuts it into segments. It runs on the general
sparse algorithms of :mod:`processing.motion._hmm` (:func:`viterbi` and
:func:`forward_backward` are re-exported here), with the emissions as isotropic
Gaussians about each state's expected step, evaluated on the fly so that no
T x S table is held in memory.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pandas as pd
from scipy import ndimage

from ..errors import SurveyError, TooFewFixesError, ValueRangeError
from ._hmm import (
    _NO_TABLE,
    _decode_chains,
    _emission_classes,
    _Graph,
    forward_backward,
    viterbi,
)

__all__ = [
    "MOTION_KINDS",
    "NO_FIX",
    "CartMotionHMM",
    "estimate_sigma",
    "forward_backward",
    "viterbi",
]

#: Motion kinds a fix can be labelled with (the simulator's truth labels use the same words).
MOTION_KINDS = ("forward", "detour-left", "detour-right", "turn", "stopped")
#: Label of rows without a position fix.
NO_FIX = "no-fix"
#: Largest ratio between the median moving step of the data and ``step`` that keeps ``step``.
STEP_TOLERANCE = 1.5
#: Steps in the running median that tells moving stretches from stops (``step_``, ``azimuth_``).
SPEED_WINDOW = 9
#: Share of the steps that must lie in moving stretches for the data to set ``step_``.
MIN_MOVING = 0.2
#: Floor on the noise estimate (m): quantised or frozen receivers give zero second differences.
SIGMA_FLOOR = 5e-4
#: Steps (and second differences) the noise, step and azimuth estimates look at, at most:
#: beyond this a regular subsample, whose medians match the full record's to a fraction
#: of a percent, saves the time on million-fix surveys.
ESTIMATE_SAMPLES = 50_000
#: Probability mass a chain's first step gives to the states other than forward and stopped.
_START_OTHER = 0.1

_FORWARD, _DETOUR_LEFT, _DETOUR_RIGHT, _TURN, _STOPPED = range(5)


# --------------------------------------------------------------------------- cart model
def _rotate(vector, angle):
    """Turn (easting, northing) vectors anticlockwise (to the left) by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack(
        [c * vector[..., 0] - s * vector[..., 1], s * vector[..., 0] + c * vector[..., 1]], -1
    )


def _check_positive(name, value, *, allow_none=False, fix=None):
    if value is None and allow_none:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if isinstance(value, bool) or not np.isfinite(number) or number <= 0:
        raise SurveyError(
            f"{name} must be a positive number, got {value!r}", fix=fix or f"pass e.g. {name}=0.05"
        )
    return number


def _check_probability(name, value):
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if isinstance(value, bool) or not 0 < number < 1:
        raise SurveyError(
            f"{name} must be a probability strictly between 0 and 1, got {value!r}",
            fix=f"pass e.g. {name}=0.9",
        )
    return number


def _check_count(name, value, minimum, *, odd=False):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise SurveyError(
            f"{name} must be a whole number >= {minimum}, got {value!r}",
            fix=f"pass e.g. {name}={minimum + 2 if odd else minimum}",
        )
    if odd and value % 2 == 0:
        raise SurveyError(
            f"{name} must be odd (as many sub-states away from the line as back, "
            f"one parallel), got {value}",
            fix=f"use {value - 1} or {value + 1}",
        )
    return int(value)


def _coordinates(easting, northing):
    e = np.asarray(easting, dtype=float)
    n = np.asarray(northing, dtype=float)
    if e.ndim != 1 or e.shape != n.shape:
        raise SurveyError(
            f"easting and northing must be 1-D and of equal length, got shapes "
            f"{e.shape} and {n.shape}",
            fix="pass one value per fix",
        )
    for name, values in (("easting", e), ("northing", n)):
        bad = np.flatnonzero(np.isinf(values))
        if bad.size:
            raise ValueRangeError(
                f"{name} is infinite at row {bad[0]}",
                column=name,
                fix="use NaN for rows without a fix",
            )
    return e, n


def _pieces(lengths, n):
    """Start index of every piece of ``lengths`` (as hmmlearn's ``lengths``)."""
    if lengths is None:
        return np.zeros(1, dtype=np.int64)
    lengths = np.asarray(lengths)
    if (
        lengths.ndim != 1
        or not np.issubdtype(lengths.dtype, np.integer)
        or (lengths < 0).any()
        or lengths.sum() != n
    ):
        raise SurveyError(
            f"lengths must be whole numbers >= 0 that add up to the {n} fixes, got {lengths!r}",
            fix="pass the number of fixes of each survey line, in order",
        )
    return np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)


def _chains(valid, piece_starts):
    """[start, stop) of every run of consecutive fixes inside one piece of ``lengths``."""
    n = valid.size
    new = np.zeros(n, dtype=bool)
    new[piece_starts[piece_starts < n]] = True
    prev_valid = np.concatenate([[False], valid[:-1]])
    begins = valid & (new | ~prev_valid)
    ends_next = np.concatenate([begins[1:], [False]]) | ~np.concatenate([valid[1:], [False]])
    starts = np.flatnonzero(begins)
    stops = np.flatnonzero(valid & ends_next) + 1
    return starts.astype(np.int64), stops.astype(np.int64)


def estimate_sigma(easting, northing, starts, stops):
    """Robust GPS noise (m per axis) from the second differences of the fixes.

    On a straight pass at constant speed the true positions are linear in the
    fix number, so the second difference ``p[i+1] - 2 p[i] + p[i-1]`` is the
    noise alone, with variance (1 + 4 + 1) σ² = 6 σ² per axis for white noise.
    Its squared length over both axes is then 6 σ² χ²(2), whose median is
    6 σ² · 2 ln 2; so ``σ = median(|Δ²p|) / sqrt(12 ln 2)``. The median ignores
    the minority of second differences taken on turns and detours, and the
    length makes the estimate independent of the survey's orientation.

    Parameters
    ----------
    easting, northing : numpy.ndarray
        Fixes (m); NaN where there is none.
    starts, stops : numpy.ndarray of int
        Chains of consecutive fixes (second differences never span two).

    Returns
    -------
    float
        σ (m), at least :data:`SIGMA_FLOOR`.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> e = 0.05 * np.arange(20000) + rng.normal(0, 0.01, 20000)
    >>> n = rng.normal(0, 0.01, 20000)
    >>> round(estimate_sigma(e, n, np.array([0]), np.array([20000])), 3)
    0.01
    """
    inner = np.zeros(easting.size, dtype=bool)
    for a, b in zip(starts, stops, strict=True):
        inner[a + 1 : b - 1] = True
    i = np.flatnonzero(inner)
    if i.size == 0:
        return SIGMA_FLOOR
    # a median of ESTIMATE_SAMPLES second differences is as good as one of millions
    i = i[:: max(1, i.size // ESTIMATE_SAMPLES)]
    dde = easting[i + 1] - 2 * easting[i] + easting[i - 1]
    ddn = northing[i + 1] - 2 * northing[i] + northing[i - 1]
    sigma = float(np.median(np.hypot(dde, ddn))) / math.sqrt(12 * math.log(2))
    return max(sigma, SIGMA_FLOOR)


def _cart_model(
    step,
    pass_spacing,
    n_detour,
    detour_angle,
    n_turn,
    azimuth,
    p_stay,
    p_parallel,
    p_sub,
    p_stopped,
):
    """States, expected steps (m) and log-transitions of the cart model, both directions."""
    heading = np.array([math.sin(azimuth), math.cos(azimuth)])  # (east, north) of +azimuth
    n_away = (n_detour - 1) // 2
    chord = pass_spacing * math.sin(math.pi / (2 * n_turn))  # chord of the turn's half circle
    kind, direction, mean = [], [], []
    first = {}  # (direction, kind-or-turn-side) -> index of the first sub-state

    def add(k, d, vectors, key):
        first[(d, key)] = len(kind)
        for v in vectors:
            kind.append(k)
            direction.append(d)
            mean.append(v)

    for d in (1, -1):
        h = d * heading
        add(_FORWARD, d, [step * h], "forward")
        for k, side in ((_DETOUR_LEFT, 1), (_DETOUR_RIGHT, -1)):
            out = step * _rotate(h, side * detour_angle)
            back = step * _rotate(h, -side * detour_angle)
            add(k, d, [out] * n_away + [step * h] + [back] * n_away, k)
        for side in (1, -1):  # a left (anticlockwise) and a right turn onto the next pass
            angles = side * math.pi * (np.arange(n_turn) + 0.5) / n_turn
            add(_TURN, d, [chord * _rotate(h, a) for a in angles], ("turn", side))
        add(_STOPPED, d, [np.zeros(2)], "stopped")
    n_states = len(kind)
    trans = np.zeros((n_states, n_states))
    p_leave = (1 - p_stay) / 5  # to either detour, either turn, or a stop
    for d in (1, -1):
        fwd = first[(d, "forward")]
        trans[fwd, fwd] = p_stay
        for key in (_DETOUR_LEFT, _DETOUR_RIGHT, ("turn", 1), ("turn", -1), "stopped"):
            trans[fwd, first[(d, key)]] = p_leave
        for key, size, end in (
            (_DETOUR_LEFT, n_detour, fwd),
            (_DETOUR_RIGHT, n_detour, fwd),
            (("turn", 1), n_turn, first[(-d, "forward")]),
            (("turn", -1), n_turn, first[(-d, "forward")]),
        ):
            s0 = first[(d, key)]
            for i in range(size):
                stay = p_parallel if key in (_DETOUR_LEFT, _DETOUR_RIGHT) and i == n_away else p_sub
                trans[s0 + i, s0 + i] = stay
                trans[s0 + i, s0 + i + 1 if i < size - 1 else end] = 1 - stay
        stop = first[(d, "stopped")]
        trans[stop, stop] = p_stopped
        trans[stop, fwd] = 1 - p_stopped
    kind = np.array(kind, dtype=np.int64)
    start = np.where(np.isin(kind, (_FORWARD, _STOPPED)), 1.0, 0.0)
    start = (1 - _START_OTHER) * start / start.sum() + _START_OTHER * (1 - start) / (
        1 - start
    ).sum()
    with np.errstate(divide="ignore"):  # log(0) = -inf marks the impossible moves
        return kind, np.array(direction), np.array(mean), np.log(start), np.log(trans)


class CartMotionHMM:
    """Segment a cart survey into forward passes, detours, turns and stops (report section 2.2).

    Each state says which step the cart makes from one fix to the next. For
    each of the two pass directions (along ``azimuth_`` and against it) there
    are: ``forward``, a step of ``step_`` along the pass; a detour to the left
    and one to the right, each of ``detour_states`` sub-states
    ((detour_states - 1) / 2 steps swerving away from the line, one parallel,
    as many swerving back); a turn to the left and one to the right onto the
    next pass in the other direction, the chords of a half circle of diameter
    ``pass_spacing``; and ``stopped`` (a step of zero), entered from and left
    to forward. Detour and turn sub-states may repeat (probability
    ``p_substay``), so a detour reaches at least the offset of its away
    sub-states and a turn may be wider than the half circle. The step observed
    from fix i to fix i+1 labels fix i; the last fix of a chain takes the label
    of the step before it.

    Parameters
    ----------
    step : float or None
        Distance between fixes when moving (m). If the median length of the
        moving steps in the data is more than :data:`STEP_TOLERANCE` times
        larger or smaller (time-triggered logging, another cart), that median is
        used instead; None always takes it from the data. See ``step_``.
    pass_spacing : float
        Distance between neighbouring passes (m): the diameter of the turns.
    detour_states : int
        Odd number of sub-states of each detour (the report's 5).
    detour_offset : float, optional
        Sideways distance (m) the away sub-states of a detour reach together;
        it sets the angle at which detours swerve. None swerves at 45°, which
        reaches ``(detour_states - 1) / 2 * step_ * sin 45°``. Raise it (or
        ``detour_states``) where the cart's tilt moves the antenna sideways,
        so that tilt is not taken for a detour (report section 4.4).
    turn_states : int, optional
        Sub-states of a turn; None derives ``round(pi * pass_spacing / 2 / step_)``
        (16 for 5 cm steps and 0.5 m passes), at least 2.
    sigma : float, optional
        GPS noise standard deviation per axis (m); estimated from the data
        (:func:`estimate_sigma`) if None.
    azimuth : float, optional
        Direction of the passes (degrees clockwise from north, either way
        along them); None estimates it from the data as the doubled-angle
        circular mean of the steps weighted by their squared length, so that
        steps in opposite directions agree and noise does not bias it.
    stop_speed : float, optional
        Step length (m per fix) at or below which the running median of
        :data:`SPEED_WINDOW` step lengths counts as standing still, when
        ``step_`` and ``azimuth_`` are estimated from the moving stretches;
        None takes ``3 * sqrt(2) * sigma_``, about three standard deviations of
        a step of pure noise. ``step_`` is then ``sqrt(median(|d|^2) - 4 sigma_^2)``
        over the moving steps d, the noise taken out of their mean square.
    p_stay : float
        Probability that forward motion continues at the next fix.
    p_parallel : float
        Probability that the parallel part of a detour continues.
    p_substay : float
        Probability that a detour's away or back sub-state, or a turn
        sub-state, repeats.
    p_stopped : float
        Probability that a stop continues.
    step_spread : float
        Standard deviation of the step about each state's expected step, as a
        fraction of that step's length (the model term added to the noise:
        uneven ground, wheel slip, changes of speed).
    posterior : bool
        Whether ``posterior_`` and ``log_likelihood_`` are available. They come
        from forward-backward (a few times the cost of Viterbi alone), run when
        either is first read, so a fit that only needs the states pays nothing.

    Attributes
    ----------
    states_ : numpy.ndarray of str
        Motion kind of every fix (one of :data:`MOTION_KINDS`, or ``"no-fix"``).
    direction_ : numpy.ndarray of int
        +1 on a pass along ``azimuth_``, -1 against it (turns and stops carry
        the direction of the pass they belong to), 0 without a fix.
    segments_ : pandas.DataFrame
        One row per run of fixes of the same kind and direction (runs also end
        where a chain does): ``start``, ``stop`` (exclusive row indices),
        ``kind``, ``direction``.
    state_index_ : numpy.ndarray of int
        Decoded model state of every fix; -1 without a fix, or for a fix alone
        in its chain (no step to observe), which is labelled ``forward`` with
        direction 0 and a NaN posterior.
    posterior_ : pandas.DataFrame or None
        Per fix, probability of each motion kind (columns :data:`MOTION_KINDS`)
        given the whole chain, summed over sub-states and directions; NaN
        without a fix. None if ``posterior=False``.
    log_likelihood_ : float or None
        Log-likelihood of the steps, summed over chains (None if ``posterior=False``).
    viterbi_log_prob_ : float
        Joint log-probability of the decoded states and the steps, over chains.
    n_states_ : int
        Number of model states.
    state_kinds_, state_directions_ : numpy.ndarray
        Kind (as in :data:`MOTION_KINDS`) and direction of every model state.
    expected_steps_ : numpy.ndarray, shape (n_states_, 2)
        Expected (easting, northing) step of every model state (m).
    sigma_ : float
        GPS noise per axis used (m).
    azimuth_ : float
        Pass direction used (degrees clockwise from north, 0 to 180).
    step_ : float
        Step between fixes used (m).
    step_from_data_ : bool
        Whether ``step_`` came from the data rather than ``step``.

    Examples
    --------
    >>> east = np.r_[0.05 * np.arange(40), np.full(10, 1.95), 1.95 + 0.05 * np.arange(1, 31)]
    >>> hmm = CartMotionHMM().fit(east, np.zeros(east.size))
    >>> hmm.segments_[["start", "stop", "kind"]].values.tolist()
    [[0, 39, 'forward'], [39, 49, 'stopped'], [49, 80, 'forward']]
    """

    def __init__(
        self,
        step=0.05,
        pass_spacing=0.5,
        detour_states=5,
        detour_offset=None,
        turn_states=None,
        sigma=None,
        azimuth=None,
        stop_speed=None,
        p_stay=0.98,
        p_parallel=0.9,
        p_substay=0.2,
        p_stopped=0.9,
        step_spread=0.1,
        posterior=True,
    ):
        self.step = step
        self.pass_spacing = pass_spacing
        self.detour_states = detour_states
        self.detour_offset = detour_offset
        self.turn_states = turn_states
        self.sigma = sigma
        self.azimuth = azimuth
        self.stop_speed = stop_speed
        self.p_stay = p_stay
        self.p_parallel = p_parallel
        self.p_substay = p_substay
        self.p_stopped = p_stopped
        self.step_spread = step_spread
        self.posterior = posterior

    def __getattr__(self, name):
        # Only reached when normal lookup fails: the posteriors are computed on first use
        # (fit decodes with Viterbi alone), or a learned attribute is read before fit.
        if name in ("posterior_", "log_likelihood_") and "_pending" in self.__dict__:
            self._forward_backward()
            return self.__dict__[name]
        if name.endswith("_") and not name.startswith("_"):
            raise AttributeError(
                f"{type(self).__name__} has no {name!r} yet: call fit(easting, northing) first"
            )
        raise AttributeError(name)

    def get_params(self, deep=True):
        """The constructor's parameters, as scikit-learn's ``get_params``.

        Parameters
        ----------
        deep : bool
            Unused (no nested estimators); kept for scikit-learn compatibility.

        Returns
        -------
        dict
            Parameter name to value.

        Examples
        --------
        >>> CartMotionHMM(step=0.1).get_params()["step"]
        0.1
        """
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params):
        """Set constructor parameters, as scikit-learn's ``set_params`` (``clone`` relies on it).

        Values are checked by :meth:`fit`, as in scikit-learn. No parameter is set
        if any name is unknown.

        Parameters
        ----------
        **params
            Parameter name to new value; the names are those of :meth:`get_params`.

        Returns
        -------
        CartMotionHMM
            This estimator.

        Examples
        --------
        >>> CartMotionHMM().set_params(step=0.1, p_stay=0.95).get_params()["step"]
        0.1
        """
        names = self._param_names()
        unknown = sorted(set(params) - set(names))
        if unknown:
            raise SurveyError(
                f"{type(self).__name__} has no parameter {', '.join(map(repr, unknown))}",
                fix=f"use one of {', '.join(names)}",
            )
        for name, value in params.items():
            setattr(self, name, value)
        return self

    @classmethod
    def _param_names(cls):
        return [name for name in inspect.signature(cls.__init__).parameters if name != "self"]

    def _checked_params(self):
        p = {
            "step": _check_positive("step", self.step, allow_none=True),
            "pass_spacing": _check_positive("pass_spacing", self.pass_spacing, fix="e.g. 0.5 (m)"),
            "detour_states": _check_count("detour_states", self.detour_states, 3, odd=True),
            "detour_offset": _check_positive("detour_offset", self.detour_offset, allow_none=True),
            "turn_states": None
            if self.turn_states is None
            else _check_count("turn_states", self.turn_states, 2),
            "sigma": _check_positive("sigma", self.sigma, allow_none=True),
            "stop_speed": _check_positive("stop_speed", self.stop_speed, allow_none=True),
            "step_spread": _check_positive("step_spread", self.step_spread, fix="e.g. 0.1"),
        }
        for name in ("p_stay", "p_parallel", "p_substay", "p_stopped"):
            p[name] = _check_probability(name, getattr(self, name))
        if self.azimuth is None:
            p["azimuth"] = None
        else:
            try:
                p["azimuth"] = float(self.azimuth)
            except (TypeError, ValueError):
                p["azimuth"] = float("nan")
            if not np.isfinite(p["azimuth"]):
                raise SurveyError(
                    f"azimuth must be a finite angle in degrees, got {self.azimuth!r}",
                    fix="pass degrees clockwise from north, or None to estimate it",
                )
        return p

    def fit(self, easting, northing, lengths=None, *, attitude=None, antenna_offset=None):
        """Decode the motion of every fix.

        Parameters
        ----------
        easting, northing : array_like, shape (n,)
            Fixes in a projected CRS (m); NaN in either marks a row without a
            fix, which splits the record into independent chains.
        lengths : array_like of int, optional
            Numbers of consecutive rows that form independent sequences (for
            example survey lines or files), adding up to n; as in hmmlearn.
        attitude : scipy.spatial.transform.Rotation, optional
            The cart's attitude at each fix, measured (IMU) or estimated from the
            track (:mod:`processing.positioning`).
            With ``antenna_offset``, the motion is decoded from the ground-point
            track (antenna − R·offset): the perturbations that the tilt explains are
            taken out first and cannot be decoded as detours, the ambiguity the
            report's section 5 names as its major source of error.
        antenna_offset : array_like, shape (3,), optional
            The antenna's offset from the ground point in the cart frame (FRD, m),
            e.g. :func:`processing.positioning.mast_offset`.

        Returns
        -------
        CartMotionHMM
            ``self``, fitted. ``ground_easting_`` and ``ground_northing_`` hold the
            track the motion was decoded from.
        """
        p = self._checked_params()
        east, north = _coordinates(easting, northing)
        if (attitude is None) != (antenna_offset is None):
            raise SurveyError(
                "attitude and antenna_offset go together",
                fix="pass both (tilt-aware decoding) or neither",
            )
        if attitude is not None:
            from ..positioning._orientation import lever_arm_correction

            east, north, _ = lever_arm_correction(
                east, north, np.zeros(east.size), attitude, antenna_offset
            )
        self.ground_easting_, self.ground_northing_ = east, north
        n = east.size
        valid = np.isfinite(east) & np.isfinite(north)
        starts, stops = _chains(valid, _pieces(lengths, n))
        long = stops - starts >= 2
        if not long.any():
            raise TooFewFixesError(
                f"no two consecutive rows both have a fix (of {n} rows, {int(valid.sum())} "
                "have one)",
                fix="pass at least two consecutive fixes in one piece of lengths",
            )
        self.sigma_ = p["sigma"] or estimate_sigma(east, north, starts, stops)
        # Steps are indexed by the fix they leave; chains of steps are [start, stop - 1).
        step_starts, step_stops = starts[long], stops[long] - 1
        in_step = np.zeros(n, dtype=bool)
        for a, b in zip(step_starts, step_stops, strict=True):
            in_step[a:b] = True
        observed = np.zeros((n, 2))
        idx = np.flatnonzero(in_step)
        observed[idx, 0] = east[idx + 1] - east[idx]
        observed[idx, 1] = north[idx + 1] - north[idx]
        # step, azimuth and speed statistics from a regular subsample of long records
        self._estimate_geometry(p, observed[idx[:: max(1, idx.size // ESTIMATE_SAMPLES)]])
        self._build(p)
        self._decode(observed, step_starts, step_stops, starts, stops, valid)
        return self

    def _estimate_geometry(self, p, steps):
        length = np.hypot(steps[:, 0], steps[:, 1])
        threshold = p["stop_speed"] or 3 * math.sqrt(2) * self.sigma_
        # Moving stretches from a running median of the step length: one noisy step cannot
        # flip its own class, so the selection neither drops short moving steps nor keeps
        # long noisy stationary ones (which would bias the median step and the azimuth).
        speed = ndimage.median_filter(length, size=SPEED_WINDOW, mode="nearest")
        moving = steps[speed > threshold]
        if p["azimuth"] is not None:
            self.azimuth_ = p["azimuth"] % 180.0
        else:
            # Doubled angles, so that a step and its opposite count for the same pass
            # direction: with z = d_north + i d_east, z^2 = |d|^2 exp(2i azimuth). Summing z^2
            # over every step weights them by |d|^2, and isotropic noise adds nothing to the
            # sum on average (E[eps^2] = 0), so stops and noise do not bias it.
            z = steps[:, 1] + 1j * steps[:, 0]
            self.azimuth_ = float(np.degrees(np.angle(np.sum(z * z)) / 2) % 180.0)
        median = None
        # Noise alone makes a few short stretches look like motion: the data overrule
        # ``step`` only when a good share of the record moves clearly above the noise.
        if len(moving) >= MIN_MOVING * len(steps):
            # A step of length L plus noise has mean square L^2 + 4 sigma^2 (2 sigma^2 per axis).
            square = float(np.median(np.sum(moving**2, axis=1))) - 4 * self.sigma_**2
            median = math.sqrt(max(square, 0.0))
            median = median if median > threshold else None
        self.step_from_data_ = median is not None and (
            p["step"] is None or not 1 / STEP_TOLERANCE <= median / p["step"] <= STEP_TOLERANCE
        )
        if self.step_from_data_:
            self.step_ = median
        elif p["step"] is None:
            raise TooFewFixesError(
                "step=None asks for the step from the data, but no stretch of steps is longer "
                f"than the stop threshold of {threshold:.3g} m",
                fix="pass step (m) or a smaller stop_speed",
            )
        else:
            self.step_ = p["step"]

    def _build(self, p):
        n_detour = p["detour_states"]
        n_away = (n_detour - 1) // 2
        if p["detour_offset"] is None:
            angle = math.pi / 4
        else:
            ratio = p["detour_offset"] / (n_away * self.step_)
            if ratio >= 1:
                raise SurveyError(
                    f"detour_offset {p['detour_offset']} m cannot be reached in {n_away} steps "
                    f"of {self.step_:.3g} m",
                    fix=f"raise detour_states above {2 * math.ceil(ratio * n_away) + 1}",
                )
            angle = math.asin(ratio)
        n_turn = p["turn_states"] or max(2, round(math.pi * p["pass_spacing"] / 2 / self.step_))
        kind, direction, mean, log_start, log_trans = _cart_model(
            self.step_,
            p["pass_spacing"],
            n_detour,
            angle,
            n_turn,
            math.radians(self.azimuth_),
            p["p_stay"],
            p["p_parallel"],
            p["p_substay"],
            p["p_stopped"],
        )
        self.n_states_ = kind.size
        self.state_kinds_ = np.array(MOTION_KINDS)[kind]
        self.state_directions_ = direction
        self.expected_steps_ = mean
        self.turn_states_ = n_turn
        self.detour_angle_ = math.degrees(angle)
        self._kind = kind
        self._log_start = log_start
        self._graph = _Graph(log_trans)
        # Isotropic Gaussian: the difference of two fixes (2 sigma^2 per axis) plus the
        # model term, proportional to the expected step's length.
        var = 2 * self.sigma_**2 + (p["step_spread"] * np.hypot(mean[:, 0], mean[:, 1])) ** 2
        self._gauss = (np.ascontiguousarray(mean), 0.5 / var, -np.log(2 * np.pi * var))
        # States that share an expected step share their Gaussian: evaluate each once.
        self._classes = _emission_classes(*self._gauss)

    def _decode(self, observed, step_starts, step_stops, starts, stops, valid):
        n = valid.size
        self.__dict__.pop("posterior_", None)
        self.__dict__.pop("log_likelihood_", None)
        self.__dict__.pop("_pending", None)
        model = (_NO_TABLE.reshape(0, self.n_states_), observed, *self._classes)
        path, chain_logp, _, _ = _decode_chains(
            self._graph, self._log_start, model, step_starts, step_stops, n,
            self._kind, len(MOTION_KINDS), posterior=False,
        )  # fmt: skip
        self.viterbi_log_prob_ = float(chain_logp.sum())
        state = np.full(n, -1, dtype=np.int64)
        has_step = np.zeros(n, dtype=bool)
        for a, b in zip(step_starts, step_stops, strict=True):
            has_step[a:b] = True
        state[has_step] = path[has_step]
        # The last fix of a chain has no step of its own: it ends the step before it.
        last = step_stops
        state[last] = state[last - 1]
        kind = np.where(state >= 0, self._kind[np.maximum(state, 0)], _FORWARD)
        direction = np.where(state >= 0, self.state_directions_[np.maximum(state, 0)], 0)
        labels = np.array(MOTION_KINDS + (NO_FIX,))
        kind = np.where(valid, kind, len(MOTION_KINDS))
        self.state_index_ = state
        self.states_ = labels[kind]
        self.direction_ = np.where(valid, direction, 0)
        self.segments_ = _segments(kind, self.direction_, starts, stops, labels)
        if not self.posterior:
            self.posterior_ = None
            self.log_likelihood_ = None
            return
        # Forward-backward costs several Viterbi passes: run it when posterior_ is first read.
        self._pending = (model, step_starts, step_stops, n, has_step, last)

    def _forward_backward(self):
        model, step_starts, step_stops, n, has_step, last = self.__dict__.pop("_pending")
        _, _, chain_ll, post = _decode_chains(
            self._graph, self._log_start, model, step_starts, step_stops, n,
            self._kind, len(MOTION_KINDS), posterior=True,
        )  # fmt: skip
        self.log_likelihood_ = float(chain_ll.sum())
        post[last] = post[last - 1]
        post[~(has_step | np.isin(np.arange(n), last))] = np.nan
        self.posterior_ = pd.DataFrame(post, columns=list(MOTION_KINDS))


def _segments(kind, direction, starts, stops, labels):
    """Runs of equal (kind, direction), also cut where a chain starts or ends."""
    n = kind.size
    cut = np.zeros(n + 1, dtype=bool)
    cut[0] = cut[n] = True
    cut[1:n] |= (kind[1:] != kind[:-1]) | (direction[1:] != direction[:-1])
    cut[starts] = True
    cut[stops] = True
    edges = np.flatnonzero(cut)
    a, b = edges[:-1], edges[1:]
    return pd.DataFrame({"start": a, "stop": b, "kind": labels[kind[a]], "direction": direction[a]})
