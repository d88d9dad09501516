"""The tuned values of the anomaly fitting, in one frozen object: :class:`AnomalySettings`.

:func:`processing.anomalies.grid_channel`, :func:`~processing.anomalies.pick_anomalies`
and :func:`~processing.anomalies.fit_anomalies` take one ``settings=`` each, so the
pipeline, the report and the panels fit with the same values. Units as in
``docs/conventions.md`` (lengths in metres).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, fields, replace

import numpy as np

from .._validation import check_count, check_number
from ..errors import SurveyError, ValueRangeError

__all__ = ["AnomalySettings", "settings_or_default"]

# the channel kinds the settings know (those of processing.anomalies.PICK_KINDS)
_KINDS = ("emi", "mag")


@dataclass(frozen=True)
class AnomalySettings:
    """How channels are gridded, picked and fitted with dipoles.

    Every field is checked when the object is made; ``dataclasses.replace`` makes a
    changed copy. The defaults are those of ``cartgps process``.

    Attributes
    ----------
    spacing : float
        Grid cell size (m): a fifth of a typical 0.5 m pass spacing resolves a shallow target.
    n_sigma : float
        Picking threshold in instrument-noise standard deviations: noise alone stays below it.
    emi_separation : float
        Closest two EMI picks (m): close pairs (0.6 m apart) keep a peak each; BIC drops extras.
    fit_radius : float
        Data within this distance (m) of a pick are fitted; a shallow EMI target is inside it.
    mag_radius_scale : float
        Magnetic windows are this many times larger: a 1/r³ anomaly is wider than an EMI one.
    group_distance : float
        Picks closer than this many window radii are fitted jointly; farther ones only through
        the sweeps, which keeps each joint fit small.
    max_extra : int
        Most dipoles a group's fit may add beyond its picks (two targets under one pick).
    min_window_points : int
        Fewest data in a window for a fit: fewer cannot fix a dipole's position and depth.
    depth_bounds : tuple of float
        (shallowest, deepest) fitted depth (m); a fit at a bound is dropped (nothing a cart sees).
    min_signal : float
        Dipoles predicting less than this many noise standard deviations anywhere in their
        window are dropped: they fit wiggles, not targets.
    emi_position_error, mag_position_error : float
        Position error (m, per axis) left after the correction, per channel kind: over a strong
        shallow target it misfits the data far beyond the instrument noise, so data errors
        and residual picks count it.
    weight_emi, weight_mag : bool
        Whether fits of that kind weight each datum by its error ("effective variance"):
        it brings EMI fits closer to the truth, but blinds a magnetic fit to the steep flanks
        that fix a 1/r³ anomaly's depth.
    sweeps : int
        Backfitting sweeps, each refitting every group on its data minus the other groups'
        model: deep targets reach past their group's window.
    model_reach : float
        A dipole's model is removed from other groups' data this far (m) from it: a 1 m deep
        EMI target still gives a quarter of its peak 1.5 m away.
    residual_rounds : int
        Rounds of picking what the fits leave, for targets the first picks missed.
    dedupe_distance : float
        Two fits of one channel closer than this (m) are one target: the stronger is kept.
    close_distance : float
        Fits closer than this (m) are refitted together by the joint position search: within
        a group the weaker of a close pair often ends between the two or off to one side.
    close_max : int
        Most fits refitted together that way (the search grows as their square).
    refit_close_emi, refit_close_mag : bool
        Whether close fits of that kind are refitted so. Not magnetic ones: a 1/r³ window also
        holds tails of farther targets, and a deep dipole soaking those up fits it better
        than the true pair.
    min_coherence : float
        Fits explaining less than this share of their window's variance are flagged unreliable.
    level_length : float
        Length (m) of the running background level along each line (and each sensor of an
        array): a sigma-clipped running median (:func:`processing.anomalies.running_level`)
        that follows an instrument's drift, several times longer than an anomaly.

    Raises
    ------
    processing.errors.ValueRangeError
        A field outside its valid range, naming the field, the rule and the fix.

    Examples
    --------
    >>> settings = AnomalySettings(fit_radius=1.2)
    >>> settings.window_radius("mag"), settings.position_error("emi")
    (1.5, 0.01)
    >>> AnomalySettings(sweeps=0)
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: AnomalySettings.sweeps must be a whole number >= 1, \
got 0. Fix: give sweeps=1 or more (1: each group fitted once, alone).
    """

    spacing: float = 0.1
    n_sigma: float = 6.0
    emi_separation: float = 0.5
    fit_radius: float = 1.0
    mag_radius_scale: float = 1.25
    group_distance: float = 1.2
    max_extra: int = 1
    min_window_points: int = 30
    depth_bounds: tuple = (0.05, 3.0)
    min_signal: float = 3.0
    emi_position_error: float = 0.01
    mag_position_error: float = 0.02
    weight_emi: bool = True
    weight_mag: bool = False
    sweeps: int = 2
    model_reach: float = 4.0
    residual_rounds: int = 1
    dedupe_distance: float = 0.3
    close_distance: float = 1.2
    close_max: int = 3
    refit_close_emi: bool = True
    refit_close_mag: bool = False
    min_coherence: float = 0.8
    level_length: float = 15.0

    def __post_init__(self):
        for name, low, strict, fix in _POSITIVE:
            value = check_number(
                f"AnomalySettings.{name}", getattr(self, name), low=low, low_open=strict, fix=fix
            )
            self._set(name, value)
        for name, low, fix in _COUNTS:
            self._set(
                name, check_count(f"AnomalySettings.{name}", getattr(self, name), low, fix=fix)
            )
        for name in _FLAGS:
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise ValueRangeError(
                    f"AnomalySettings.{name} must be True or False, got {value!r}",
                    fix=f"give {name}=True or {name}=False",
                )
        if self.min_coherence > 1:
            raise ValueRangeError(
                f"AnomalySettings.min_coherence is a share of variance, at most 1, "
                f"got {self.min_coherence:g}",
                fix="give min_coherence between 0 and 1 (e.g. 0.8)",
            )
        self._set("depth_bounds", _depth_bounds(self.depth_bounds))

    def _set(self, name, value):
        object.__setattr__(self, name, value)

    @staticmethod
    def _kind(kind):
        if kind not in _KINDS:
            raise ValueRangeError(
                f"unknown channel kind {kind!r}", fix=f"give one of {', '.join(_KINDS)}"
            )
        return kind

    def window_radius(self, kind):
        """Fit window radius (m) of a channel kind (magnetic: ``mag_radius_scale`` larger)."""
        return self.fit_radius * (self.mag_radius_scale if self._kind(kind) == "mag" else 1.0)

    def position_error(self, kind):
        """Position error (m, per axis) of a channel kind's data."""
        return getattr(self, f"{self._kind(kind)}_position_error")

    def with_position_error(self, error):
        """A copy whose position errors are at least ``error`` (m, per axis; None: this one).

        The defaults are what a good correction leaves; a correction that estimates it
        leaves more (:func:`processing.correct`, ``position_error_m``) raises them, so the
        fits count that error in their data errors instead of mistaking it for signal.

        Examples
        --------
        >>> s = AnomalySettings().with_position_error(0.025)
        >>> s.position_error("emi"), s.position_error("mag")
        (0.025, 0.025)
        >>> AnomalySettings().with_position_error(None) == AnomalySettings()
        True
        """
        if error is None or not np.isfinite(error):
            return self
        return replace(
            self,
            emi_position_error=max(self.emi_position_error, float(error)),
            mag_position_error=max(self.mag_position_error, float(error)),
        )

    def weighted(self, kind):
        """Whether a channel kind's fits weight each datum by its error."""
        return getattr(self, f"weight_{self._kind(kind)}")

    def refits_close(self, kind):
        """Whether a channel kind's close fits are refitted together."""
        return getattr(self, f"refit_close_{self._kind(kind)}")

    def pick_options(self, kind):
        """Keyword arguments of :func:`processing.anomalies.pick` for a channel kind."""
        return {"min_separation": self.emi_separation} if self._kind(kind) == "emi" else {}

    def as_dict(self):
        """The fields by name (``AnomalySettings(**s.as_dict()) == s``)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


# (field, lowest value, whether strictly above it, how to fix it)
_POSITIVE = (
    ("spacing", 0.0, True, "give the grid cell size in metres (e.g. spacing=0.1)"),
    ("n_sigma", 0.0, True, "give the picking threshold in noise standard deviations (e.g. 6)"),
    ("emi_separation", 0.0, False, "give the closest EMI picks in metres (e.g. 0.5)"),
    ("fit_radius", 0.0, True, "give the fit window radius in metres (e.g. fit_radius=1.0)"),
    ("mag_radius_scale", 0.0, True, "give the magnetic window's scale (e.g. 1.25)"),
    ("group_distance", 0.0, False, "give the grouping distance in window radii (e.g. 1.2)"),
    ("min_signal", 0.0, False, "give the least signal in noise standard deviations (e.g. 3)"),
    ("emi_position_error", 0.0, False, "give the position error in metres (e.g. 0.01)"),
    ("mag_position_error", 0.0, False, "give the position error in metres (e.g. 0.02)"),
    ("model_reach", 0.0, True, "give the model's reach in metres (e.g. 4.0)"),
    ("dedupe_distance", 0.0, False, "give the dedupe distance in metres (e.g. 0.3)"),
    ("close_distance", 0.0, False, "give the close-fit distance in metres (e.g. 1.2)"),
    ("min_coherence", 0.0, False, "give min_coherence between 0 and 1 (e.g. 0.8)"),
    ("level_length", 0.0, True, "give the running level's length along track in metres (e.g. 15)"),
)
# (field, least value, how to fix it)
_COUNTS = (
    ("max_extra", 0, "give max_extra=0 or more"),
    ("min_window_points", 1, "give min_window_points=1 or more (e.g. 30)"),
    ("sweeps", 1, "give sweeps=1 or more (1: each group fitted once, alone)"),
    ("residual_rounds", 0, "give residual_rounds=0 or more (0: no residual picking)"),
    ("close_max", 2, "give close_max=2 or more (the fits of a close pair)"),
)
_FLAGS = ("weight_emi", "weight_mag", "refit_close_emi", "refit_close_mag")


def _depth_bounds(bounds):
    """The depth bounds as a (shallowest, deepest) tuple of floats, 0 < shallowest < deepest."""
    fix = "give depth_bounds=(shallowest, deepest) in metres, e.g. (0.05, 3.0)"
    values = tuple(bounds) if isinstance(bounds, (tuple, list)) else ()
    if len(values) != 2 or not all(
        isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values
    ):
        raise ValueRangeError(
            f"AnomalySettings.depth_bounds must be two depths (m), got {bounds!r}", fix=fix
        )
    low, high = (float(v) for v in values)
    if not 0 < low < high < float("inf"):
        raise ValueRangeError(
            f"AnomalySettings.depth_bounds must satisfy 0 < shallowest < deepest, "
            f"got ({low:g}, {high:g})",
            fix=fix,
        )
    return (low, high)


def settings_or_default(settings):
    """``settings``, or the defaults for None; a SurveyError for anything else.

    Examples
    --------
    >>> settings_or_default(None) == AnomalySettings()
    True
    """
    if settings is None:
        return AnomalySettings()
    if not isinstance(settings, AnomalySettings):
        raise SurveyError(
            f"settings must be an AnomalySettings, got {type(settings).__name__}",
            fix="give settings=processing.anomalies.AnomalySettings(...) or leave it out",
        )
    return settings
