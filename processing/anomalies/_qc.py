"""Field QC of one survey against its data-quality objectives: :func:`survey_qc`.

Every figure comes with its unit, its threshold (:class:`QCSettings`, the line spacing's
the sensor footprint) and a status: ``pass``, ``fail``, ``info`` (reported, with no
objective to judge it by) or ``not measured`` (with the reason). The figures are taken
on the corrected positions, pass by pass (:mod:`processing.anomalies._qc_tracks`).
``cartgps process``, the report and the QC panel all call :func:`survey_qc`; its
:meth:`SurveyQC.record` goes into the GeoPackage as the ``qc`` metadata record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import ValueRangeError
from ..positioning import FIX_TYPES
from ._coverage import default_footprint
from ._levels import levelled_readings
from ._qc_settings import QCSettings
from ._qc_tracks import along_track_steps, long_passes, neighbour_distances, survey_passes

__all__ = ["QC_COLUMNS", "QC_STATUSES", "SurveyQC", "survey_qc"]

#: The columns of :attr:`SurveyQC.table`.
QC_COLUMNS = ("check", "value", "unit", "threshold", "status", "source", "note")
#: What a figure's ``status`` may be.
QC_STATUSES = ("pass", "fail", "info", "not measured")


@dataclass(frozen=True, eq=False)
class SurveyQC:
    """The field-QC figures of one survey.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per figure (:data:`QC_COLUMNS`): ``check`` (its name), ``value`` (NaN when
        not measured), ``unit``, ``threshold`` (NaN when none: the figure must not exceed
        it), ``status`` (:data:`QC_STATUSES`), ``source`` (where a value came from:
        ``measured``, ``given``, ``estimated``, ...) and ``note`` (the reason when not
        measured, else a short explanation).
    settings : QCSettings
        The thresholds used.
    footprint_m : float
        The sensor footprint (m): the line-spacing threshold.
    spacing : numpy.ndarray
        Every along-track step between consecutive readings of a pass (m), for the
        spacing histogram.
    """

    table: pd.DataFrame
    settings: QCSettings
    footprint_m: float
    spacing: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def failed(self):
        """The rows of :attr:`table` whose status is ``fail``."""
        return self.table[self.table["status"] == "fail"]

    @property
    def passed(self):
        """True when no figure failed its threshold."""
        return not len(self.failed)

    def record(self):
        """The QC as plain JSON-able data (the GeoPackage's ``qc`` metadata record)."""
        figures = []
        for row in self.table.itertuples(index=False):
            figures.append(
                {
                    name: (None if isinstance(v, float) and math.isnan(v) else v)
                    for name, v in zip(QC_COLUMNS, row, strict=True)
                }
            )
        return {
            "passed": self.passed,
            "footprint_m": self.footprint_m,
            "settings": self.settings.as_dict(),
            "figures": figures,
        }

    def failure_lines(self):
        """One line per failed check: its value against its threshold, with its unit."""
        return [
            f"QC fail: {r.check} {r.value:.3g} {r.unit} > {r.threshold:.3g} {r.unit}"
            + (f" ({r.note})" if r.note else "")
            for r in self.failed.itertuples(index=False)
        ]


def _row(check, value, unit, threshold=None, *, source="measured", note="", status=None):
    """One figure; its status from the value and threshold unless given."""
    value = np.nan if value is None else float(value)
    limit = np.nan if threshold is None else float(threshold)
    if status is None:
        if not np.isfinite(value):
            status = "not measured"
        elif not np.isfinite(limit):
            status = "info"
        else:
            status = "pass" if value <= limit else "fail"
    return {
        "check": check,
        "value": value,
        "unit": unit,
        "threshold": limit,
        "status": status,
        "source": source,
        "note": note,
    }


def _spread(check, values, unit, threshold, reason, note=""):
    """The median and 95th-percentile rows of ``values`` (``reason`` when there are none)."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if not values.size:
        return [
            _row(f"{check} {q}", None, unit, threshold, source="none", note=reason)
            for q in ("median", "p95")
        ]
    return [
        _row(f"{check} median", np.median(values), unit, threshold, note=note),
        _row(f"{check} p95", np.quantile(values, 0.95), unit, threshold, note=note),
    ]


def _along_track(spacing, duration, settings, time_reason):
    """Along-track spacing (median, p95, share over) and speed rows."""
    limit = settings.max_sample_spacing_m
    empty = "no pass has two readings (the decoded turns, line changes and gaps leave none)"
    rows = _spread("along-track spacing", spacing, "m", limit, empty)
    share = float(np.mean(spacing > limit)) if spacing.size else None
    note = f"share of along-track steps over {limit:g} m" if spacing.size else empty
    rows.append(
        _row(
            "along-track share over",
            share,
            "share",
            settings.max_share_over_spacing,
            source="measured" if spacing.size else "none",
            note=note,
        )
    )
    if duration is None:
        reason = time_reason
    else:
        ok = np.isfinite(duration) & (duration > 0)
        spacing, duration = spacing[ok], duration[ok]
        reason = "no two readings of a pass have increasing times"
    speed = spacing / duration if duration is not None else np.empty(0)
    rows.extend(_spread("speed", speed, "m/s", settings.max_speed_m_s, reason))
    return rows


def _line_spacing(distances, footprint_m, settings, passes):
    """Line-spacing rows: median and p95 of the distances to the neighbouring passes."""
    n_passes = len(np.unique(passes[passes >= 0]))
    reason = (
        f"fewer than two passes of {settings.min_pass_m:g} m or more (no line labels or "
        "decoded turns split the track)"
        if n_passes < 2
        else f"no pass has a neighbour within {settings.pass_search_m:g} m"
    )
    note = f"distance to the nearest fix of the neighbouring pass, {n_passes} passes"
    return _spread("line spacing", distances.ravel(), "m", footprint_m, reason, note)


def _quality(survey, settings):
    """The GPS quality mix: fix types, HDOP and the receiver's sigmas, where recorded."""
    rows = []
    quality = survey.get("fix_quality")
    if quality is None:
        rows.append(
            _row("fix types", None, "share", source="none", note="the survey records no fix type")
        )
    else:
        q = pd.to_numeric(pd.Series(quality), errors="coerce")
        names = q.map(lambda c: FIX_TYPES.get(int(c), "unknown") if np.isfinite(c) else "unknown")
        for name, share in names.value_counts(normalize=True, sort=False).items():
            rows.append(_row(f"fix type {name}", share, "share", note="share of the readings"))
    hdop = survey.get("hdop")
    hdop = None if hdop is None else np.where(np.asarray(hdop, float) > 0, hdop, np.nan)
    rows.extend(
        _spread(
            "HDOP",
            [] if hdop is None else hdop,
            "",
            settings.max_hdop,
            "the survey records no HDOP",
        )
    )
    se, sn = survey.get("sigma_easting"), survey.get("sigma_northing")
    sigma = []
    if se is not None and sn is not None:  # per axis, as fix_noise_scale takes them
        sigma = np.sqrt((np.asarray(se, float) ** 2 + np.asarray(sn, float) ** 2) / 2)
    rows.extend(
        _spread(
            "receiver sigma",
            sigma,
            "m",
            settings.max_receiver_sigma_m,
            "the survey records no receiver sigmas",
        )
    )
    return rows


def _run_parameters(params, settings):
    """Latency, mast height and the residual position error the correction records."""
    rows = []
    source = params.get("latency_source", "none")
    if params.get("latency_s") is not None:
        rows.append(
            _row(
                "latency",
                params["latency_s"],
                "s",
                source=source,
                status="info",
                note=_interval(params.get("latency_interval_s"), "s"),
            )
        )
    elif params.get("latency_distance_m") is not None:
        rows.append(
            _row(
                "latency",
                params["latency_distance_m"],
                "m",
                source=source,
                status="info",
                note=_interval(params.get("latency_distance_interval_m"), "m"),
            )
        )
    else:
        rows.append(
            _row(
                "latency",
                None,
                "s",
                source=source,
                status="info",
                note=params.get("latency_reason") or "no latency applied",
            )
        )
    height = params.get("antenna_height")
    note = (
        _interval(params.get("antenna_height_interval_m"), "m")
        if height is not None
        else params.get("antenna_height_reason") or "no mast height used"
    )
    source = params.get("antenna_height_source", "none")
    rows.append(_row("mast height", height, "m", source=source, status="info", note=note))
    error = params.get("position_error_m")
    reason = (
        ""
        if error is not None
        else "the correction gives no estimate"
        + (f": {params['tilt_reason']}" if params.get("tilt_reason") else "")
    )
    rows.append(
        _row(
            "residual position error",
            error,
            "m",
            settings.max_position_error_m,
            source=params.get("position_error_source", "none"),
            note=reason,
        )
    )
    return rows


def _interval(interval, unit):
    if not interval:
        return ""
    low, high = interval
    return f"95 % interval {low:.3g} to {high:.3g} {unit}"


def _noise(survey, correction, channels, noise, settings):
    """One row per channel: the instrument noise as ``process`` measures it."""
    rows = []
    measured = dict(noise or {})
    for channel, unit in {**dict.fromkeys(measured, ""), **channels}.items():
        source = "process" if channel in measured else "measured"
        if channel not in measured:
            measured[channel] = levelled_readings(
                survey, correction.easting, correction.northing, channel
            )[1]
        rows.append(
            _row(
                f"noise {channel}",
                measured[channel],
                unit,
                settings.max_noise.get(channel),
                source=source,
                note="standard deviation from along-track second differences",
            )
        )
    return rows


def survey_qc(survey, correction, *, channels=None, noise=None, footprint=None, settings=None):
    """Field QC of a corrected survey: each figure against its threshold.

    Along-track spacing and speed are taken between consecutive readings of one pass
    (:func:`processing.anomalies._qc_tracks.survey_passes`: positioned readings of one line
    and sensor, the decoded turns and logging gaps ending a pass); speed only where the
    survey has time. The line spacing is the distance from each fix of a pass to the nearest
    fix of the neighbouring pass on each side, within ``settings.pass_search_m``. The
    latency, mast height and residual position error are the correction's own records
    (``latency_*``, ``antenna_height*``, ``position_error_m`` and their sources).

    Parameters
    ----------
    survey : Survey
        The survey.
    correction : Correction
        Its correction (:func:`processing.correct`).
    channels : dict of str to str, optional
        Channels whose instrument noise to report, with their unit (``{"EM61": "mV"}``).
    noise : dict of str to float, optional
        The noise ``process`` measured per channel (the data's unit); a channel of
        ``channels`` not in it is measured here as ``process`` does
        (:func:`processing.anomalies.levelled_readings`); one only here has no unit.
    footprint : float, optional
        The sensor's swath width across track (m): the line-spacing threshold; None: the
        instrument's (:func:`processing.anomalies.default_footprint`).
    settings : QCSettings, optional
        Thresholds; the defaults if None.

    Returns
    -------
    SurveyQC

    Examples
    --------
    >>> from processing import correct
    >>> from processing.simulation import realistic_survey
    >>> s = realistic_survey(seed=1).to_survey()
    >>> qc = survey_qc(s, correct(s, "smoother"))
    >>> row = qc.table.set_index("check").loc["along-track spacing median"]
    >>> round(float(row["value"]), 3), row["unit"], row["status"]
    (0.05, 'm', 'pass')
    """
    settings = QCSettings() if settings is None else settings
    if not isinstance(settings, QCSettings):
        raise ValueRangeError(
            f"settings must be a QCSettings, got {type(settings).__name__}",
            fix="give settings=processing.anomalies.QCSettings(...) or leave it out",
        )
    footprint = default_footprint(survey)[0] if footprint is None else float(footprint)
    if not footprint > 0 or not np.isfinite(footprint):
        raise ValueRangeError(
            f"footprint must be finite and > 0 m, got {footprint!r}",
            fix="give the sensor's swath width across track in metres (e.g. 1.0)",
        )
    east, north = np.asarray(correction.easting, float), np.asarray(correction.northing, float)
    time = survey.get("time")
    time_reason = "the survey has no time stamps (distance-triggered)"
    if time is not None and not np.isfinite(np.asarray(time, float)).any():
        time, time_reason = None, "the survey's time column holds no times"
    states = correction.motion_state
    turning = None if states is None else np.asarray(states, dtype=object) == "turn"
    passes = survey_passes(
        east,
        north,
        line=survey.get("line"),
        sensor=survey.get("sensor"),
        time=time,
        turning=turning,
        max_step_m=settings.pass_search_m,
    )
    spacing, duration = along_track_steps(east, north, passes, time)
    rows = _along_track(spacing, duration, settings, time_reason)
    lines = long_passes(east, north, passes, settings.min_pass_m)
    distances = neighbour_distances(east, north, lines, search_m=settings.pass_search_m)
    rows.extend(_line_spacing(distances, footprint, settings, lines))
    rows.extend(_quality(survey, settings))
    no_fix = float(np.mean(~(np.isfinite(east) & np.isfinite(north)))) if east.size else None
    rows.append(
        _row(
            "readings without a fix",
            no_fix,
            "share",
            settings.max_no_fix_share,
            note="share of the readings with no corrected position",
        )
    )
    rows.extend(_run_parameters(correction.parameters, settings))
    rows.extend(_noise(survey, correction, dict(channels or {}), noise, settings))
    table = pd.DataFrame(rows, columns=list(QC_COLUMNS))
    return SurveyQC(table, settings, footprint, spacing)
