"""The field-QC thresholds: :class:`QCSettings` and the small TOML file that sets them.

The defaults are the data-quality objectives usually written into UXO geophysical
work plans (README, "Field QC"): along-track sample spacing ≤ 0.25 m for ≥ 98 % of the
readings, line spacing ≤ the sensor footprint, speed ≤ 1.5 m/s, at most 2 % of the
readings without a position fix, and a residual position error ≤ 0.10 m per axis (a
95 % horizontal radius of 2.45 σ ≈ 0.25 m, the usual positioning objective for seeded
items). Units are in the field names (``_m`` metres, ``_m_s`` metres per second); a
``share`` is a fraction of the readings, 0 to 1.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..errors import SurveyError, ValueRangeError

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, before it joined the standard library
    import tomli as tomllib

__all__ = ["QCSettings", "read_qc_settings"]


@dataclass(frozen=True)
class QCSettings:
    """Thresholds of the field QC (:func:`processing.anomalies.survey_qc`).

    Parameters
    ----------
    max_sample_spacing_m : float
        Along-track distance between consecutive readings (m) that counts as a gap in the
        sampling; the median and 95th percentile must not exceed it either.
    max_share_over_spacing : float
        Largest share (0-1) of the along-track steps allowed over ``max_sample_spacing_m``
        (0.02: ≥ 98 % of the readings within it).
    max_speed_m_s : float
        Largest median and 95th-percentile cart speed (m/s). 1.5 m/s is the upper end of
        the 1-1.5 m/s usually allowed for cart-towed EMI: faster, an EM61-MK2's stacked
        reading (its output averages over the time it logs) smears an anomaly over more than
        its 0.25 m spacing budget at the usual 10 Hz, and a receiver latency moves the
        readings further (lag × speed).
    max_no_fix_share : float
        Largest share (0-1) of the readings without a usable position fix (the same 98 %
        completeness as the spacing rule).
    max_position_error_m : float
        Largest residual position error the correction may leave (m per axis, one sigma):
        2.45 × 0.10 m ≈ 0.25 m is the 95 % horizontal radius of the usual objective.
    max_hdop : float
        Largest median and 95th-percentile HDOP, where the survey records it.
    max_receiver_sigma_m : float
        Largest median and 95th-percentile receiver one-sigma error (m per axis), where the
        survey records it (RTKLIB ``sdn``/``sde``); as ``max_position_error_m`` by default.
    pass_search_m : float
        How far (m) from a fix another pass may lie and still be its neighbour for the line
        spacing; farther, that side of the pass is the survey's edge.
    min_pass_m : float
        Shortest pass (m along track) that counts for the line spacing: the few fixes between
        a decoded turn and a line change are none.
    max_noise : dict of str to float
        Largest instrument noise per channel (the data's unit, mV or nT), for the channels
        that have an objective; a channel without one is reported, not judged.

    Examples
    --------
    >>> QCSettings().max_sample_spacing_m, QCSettings(max_speed_m_s=1.0).max_speed_m_s
    (0.25, 1.0)
    >>> QCSettings(max_no_fix_share=2)
    Traceback (most recent call last):
    ...
    processing.errors.ValueRangeError: QCSettings.max_no_fix_share must lie in [0.0, 1.0], got 2. \
Fix: give a share of the readings between 0 and 1 (e.g. 0.02).
    """

    max_sample_spacing_m: float = 0.25
    max_share_over_spacing: float = 0.02
    max_speed_m_s: float = 1.5
    max_no_fix_share: float = 0.02
    max_position_error_m: float = 0.10
    max_hdop: float = 4.0
    max_receiver_sigma_m: float = 0.10
    pass_search_m: float = 5.0
    min_pass_m: float = 1.0
    max_noise: dict = field(default_factory=dict)

    def __post_init__(self):
        for name, high, fix in _RULES:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueRangeError(f"QCSettings.{name} must be a number, got {value!r}", fix=fix)
            low_open = high is None
            ok = value > 0 if low_open else 0 <= value <= high
            if not ok or value != value or value == float("inf"):
                rule = "must be finite and > 0" if low_open else f"must lie in [0.0, {high}]"
                raise ValueRangeError(f"QCSettings.{name} {rule}, got {value!r}", fix=fix)
            object.__setattr__(self, name, float(value))
        if not isinstance(self.max_noise, dict):
            raise ValueRangeError(
                f"QCSettings.max_noise must map channels to noise levels, got {self.max_noise!r}",
                fix="give e.g. max_noise={'EM61': 2.0} (the data's unit)",
            )
        noise = {}
        for channel, value in self.max_noise.items():
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
                raise ValueRangeError(
                    f"QCSettings.max_noise[{channel!r}] must be a number > 0, got {value!r}",
                    fix="give the largest noise standard deviation in the data's unit, e.g. 2.0",
                )
            noise[str(channel)] = float(value)
        object.__setattr__(self, "max_noise", noise)

    def as_dict(self):
        """The fields by name (``QCSettings(**s.as_dict()) == s``)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


# (field, highest value or None for "> 0", how to fix it)
_RULES = (
    ("max_sample_spacing_m", None, "give the spacing in metres (e.g. 0.25)"),
    ("max_share_over_spacing", 1.0, "give a share of the readings between 0 and 1 (e.g. 0.02)"),
    ("max_speed_m_s", None, "give the speed in metres per second (e.g. 1.5)"),
    ("max_no_fix_share", 1.0, "give a share of the readings between 0 and 1 (e.g. 0.02)"),
    ("max_position_error_m", None, "give the error in metres per axis (e.g. 0.10)"),
    ("max_hdop", None, "give the HDOP (e.g. 4)"),
    ("max_receiver_sigma_m", None, "give the sigma in metres per axis (e.g. 0.10)"),
    ("pass_search_m", None, "give the distance in metres (e.g. 5)"),
    ("min_pass_m", None, "give the length in metres (e.g. 1)"),
)


def read_qc_settings(path):
    r"""The :class:`QCSettings` of a small TOML file; keys left out keep their defaults.

    The file holds top-level keys named as :class:`QCSettings`' fields and, optionally,
    a table ``[max_noise]`` of channel = largest noise. Read with the standard
    library's :mod:`tomllib`.

    Parameters
    ----------
    path : str or Path
        The settings file.

    Returns
    -------
    QCSettings

    Raises
    ------
    processing.errors.SurveyError
        The file cannot be read or parsed, holds a key that is no threshold, or a value
        that breaks its rule; the message names the file, the key, the rule and the fix.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "qc.toml"
    >>> _ = f.write_text("max_speed_m_s = 1.0\n[max_noise]\nEM61 = 2.5\n")
    >>> s = read_qc_settings(f)
    >>> s.max_speed_m_s, s.max_noise, s.max_sample_spacing_m
    (1.0, {'EM61': 2.5}, 0.25)
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise SurveyError(
            f"cannot read the QC settings file ({getattr(err, 'strerror', None) or err})",
            path=path,
            fix="check the path of --qc-settings",
        ) from None
    try:
        values = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SurveyError(
            f"not a valid TOML file ({err})",
            path=path,
            fix="write one 'key = value' per line, e.g. max_speed_m_s = 1.5",
        ) from None
    known = [f.name for f in fields(QCSettings)]
    for key in values:
        if key not in known:
            raise SurveyError(
                f"unknown QC setting {key!r}",
                path=path,
                fix=f"use only the keys {', '.join(known)}",
            )
    try:
        return QCSettings(**values)
    except ValueRangeError as err:
        raise SurveyError(err.rule, path=path, fix=err.fix) from None
