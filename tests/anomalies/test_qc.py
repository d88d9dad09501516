"""Field QC (processing.anomalies.survey_qc): each figure against a brute-force computation.

The simulated surveys are set up unlike the defaults (other step, speed, pass spacing,
azimuth, dropped fixes, no time) so that the truth each figure should find is known.
"""

import numpy as np
import pandas as pd
import pytest
from _helpers import REAL

from processing import Survey, correct, read_survey, write_geopackage
from processing.anomalies import (
    QCSettings,
    long_passes,
    neighbour_distances,
    read_qc_settings,
    survey_passes,
    survey_qc,
)
from processing.errors import SurveyError, ValueRangeError
from processing.io import read_geopackage
from processing.simulation import realistic_survey

GAP = 5.0  # a time step over 5 median steps is a logging gap (the QC's rule)


def _figures(qc):
    return qc.table.set_index("check")


def _value(qc, check):
    return float(_figures(qc).loc[check, "value"])


def _status(qc, check):
    return _figures(qc).loc[check, "status"]


def _straight(**kwargs):
    """A realistic survey without detours, its correction (smoother) and survey."""
    sim = realistic_survey(detours=(), **kwargs)
    survey = sim.to_survey()
    return sim, survey, correct(survey, "smoother")


def brute_steps(east, north, line, time, turning):
    """Along-track steps (m) and their durations (s), by a plain walk over the rows."""
    positioned = [i for i in range(len(east)) if np.isfinite(east[i]) and np.isfinite(north[i])]
    # the median time step over consecutive positioned, non-turning rows of one line
    kept = [i for i in positioned if not turning[i]]
    dts = (
        [time[b] - time[a] for a, b in zip(kept, kept[1:], strict=False)]
        if time is not None
        else []
    )
    positive = [d for d in dts if d > 0]
    limit = GAP * float(np.median(positive)) if positive else np.inf
    steps, durations = [], []
    previous = None
    for i in range(len(east)):
        if turning[i]:
            previous = None  # a turn ends the pass
            continue
        if not (np.isfinite(east[i]) and np.isfinite(north[i])):
            continue  # a reading without a fix is stepped over
        if previous is not None and line is not None and line[i] != line[previous]:
            previous = None
        if previous is not None and time is not None:
            dt = time[i] - time[previous]
            if dt > limit or dt < 0:
                previous = None
        if previous is not None:
            step = np.hypot(east[i] - east[previous], north[i] - north[previous])
            if step <= 5.0:  # a jump beyond the pass search distance ends the pass
                steps.append(step)
                durations.append(np.nan if time is None else time[i] - time[previous])
            else:
                previous = None  # the new pass starts here
        previous = i
    return np.array(steps), np.array(durations)


def brute_line_spacing(east, north, passes, direction, search=5.0):
    """Per fix: the nearest fix of the nearest pass on the left and right (O(n²) loops)."""
    out = np.full((len(east), 2), np.nan)
    points = np.column_stack([east, north])
    left = np.array([-direction[1], direction[0]])
    labels = sorted(set(passes[passes >= 0]))
    for i in np.flatnonzero(passes >= 0):
        for j in labels:
            if j == passes[i]:
                continue
            other = points[passes == j]
            d = np.hypot(*(other - points[i]).T)
            k = int(np.argmin(d))
            if d[k] > search:
                continue
            offset = other[k] - points[i]
            across, along = offset @ left, offset @ direction
            if abs(across) < abs(along):
                continue
            side = 0 if across > 0 else 1
            if not d[k] >= out[i, side]:  # NaN (none yet) or nearer
                out[i, side] = d[k]
    return out


@pytest.mark.parametrize(
    "options",
    [
        {"seed": 3, "step": 0.05, "sample_interval": 0.1},  # 0.5 m/s, the defaults' pace
        {"seed": 4, "step": 0.12, "sample_interval": 0.05, "azimuth": 30.0},  # a faster cart
        {"seed": 5, "step": 0.3, "sample_interval": 0.2, "pass_spacing": 1.2},  # too sparse
    ],
)
def test_along_track_spacing_and_speed_against_a_walk_over_the_rows(options):
    sim, survey, correction = _straight(n_passes=4, pass_length=8.0, **options)
    qc = survey_qc(survey, correction)
    turning = correction.motion_state == "turn"
    steps, durations = brute_steps(
        correction.easting, correction.northing, survey.get("line"), survey.get("time"), turning
    )
    assert _value(qc, "along-track spacing median") == pytest.approx(np.median(steps), abs=1e-12)
    assert _value(qc, "along-track spacing p95") == pytest.approx(
        np.quantile(steps, 0.95), abs=1e-12
    )
    assert _value(qc, "along-track share over") == pytest.approx(np.mean(steps > 0.25))
    speed = steps / durations
    assert _value(qc, "speed median") == pytest.approx(np.median(speed), rel=1e-12)
    assert _value(qc, "speed p95") == pytest.approx(np.quantile(speed, 0.95), rel=1e-12)
    # and the truth the simulator drove: its step along the ground and its pace
    truth_speed = options["step"] / options["sample_interval"]
    assert _value(qc, "along-track spacing median") == pytest.approx(options["step"], rel=0.05)
    assert _value(qc, "speed median") == pytest.approx(truth_speed, rel=0.05)
    assert _status(qc, "speed median") == ("pass" if truth_speed <= 1.5 else "fail")
    sparse = options["step"] > 0.25
    assert _status(qc, "along-track share over") == ("fail" if sparse else "pass")


def test_steps_never_span_a_logging_gap_or_a_line_change():
    sim, survey, correction = _straight(seed=6, n_passes=3, pass_length=6.0)
    t = survey.fixes["time"].to_numpy().copy()
    t[200:] += 30.0  # logging paused for 30 s in the middle of a pass
    survey.fixes["time"] = t
    qc = survey_qc(survey, correction)
    # the pause (and the turns between lines) would give steps of metres or more
    assert _value(qc, "along-track spacing p95") < 0.06
    steps, _ = brute_steps(
        correction.easting, correction.northing, survey.get("line"), t,
        correction.motion_state == "turn",
    )  # fmt: skip
    assert _value(qc, "along-track spacing median") == pytest.approx(np.median(steps), abs=1e-12)


@pytest.mark.parametrize(("spacing", "azimuth", "seed"), [(0.5, 90.0, 7), (1.2, 20.0, 8)])
def test_line_spacing_against_brute_force_and_the_simulated_spacing(spacing, azimuth, seed):
    sim, survey, correction = _straight(
        seed=seed, n_passes=5, pass_length=6.0, pass_spacing=spacing, azimuth=azimuth,
        step=0.1, sample_interval=0.2,
    )  # fmt: skip
    qc = survey_qc(survey, correction, footprint=1.0)
    passes = survey_passes(
        correction.easting, correction.northing, line=survey.get("line"),
        time=survey.get("time"), turning=correction.motion_state == "turn",
    )  # fmt: skip
    passes = long_passes(correction.easting, correction.northing, passes, 1.0)
    assert len(set(passes[passes >= 0])) == 5
    # the brute force takes each pass's true direction: odd passes run back
    heading = np.radians(azimuth)
    forward = np.array([np.sin(heading), np.cos(heading)])
    brute = np.full((len(passes), 2), np.nan)
    for k in sorted(set(passes[passes >= 0])):
        rows = passes == k
        e, n = correction.easting[rows], correction.northing[rows]
        sign = 1.0 if (np.array([e[-1] - e[0], n[-1] - n[0]]) @ forward) > 0 else -1.0
        one = brute_line_spacing(correction.easting, correction.northing, passes, sign * forward)
        brute[rows] = one[rows]
    fast = neighbour_distances(correction.easting, correction.northing, passes)
    np.testing.assert_allclose(fast, brute, atol=1e-12)
    assert _value(qc, "line spacing median") == pytest.approx(np.nanmedian(brute), abs=1e-12)
    assert _value(qc, "line spacing p95") == pytest.approx(np.nanquantile(brute, 0.95), abs=1e-12)
    # the simulated pass spacing, within the GPS noise and the smoother's wobble
    assert _value(qc, "line spacing median") == pytest.approx(spacing, rel=0.05)
    assert _status(qc, "line spacing median") == ("pass" if spacing <= 1.0 else "fail")


def test_a_missing_pass_doubles_the_line_spacing_where_it_was():
    sim, survey, correction = _straight(seed=9, n_passes=6, pass_length=6.0, pass_spacing=0.5)
    keep = survey.get("line") != 3
    sub = Survey(
        survey.fixes[keep].reset_index(drop=True),
        table=survey.table[keep].reset_index(drop=True),
        crs=survey.crs,
        roles=survey.roles,
    )
    sub_correction = correct(sub, "smoother")
    qc = survey_qc(sub, sub_correction, footprint=0.75)
    assert _value(qc, "line spacing median") == pytest.approx(0.5, rel=0.05)
    # passes 2 and 4 see each other 1 m apart on one side: over a tenth of the figures
    assert _value(qc, "line spacing p95") == pytest.approx(1.0, rel=0.05)
    assert _status(qc, "line spacing p95") == "fail"
    whole = survey_qc(survey, correction, footprint=0.75)
    assert _status(whole, "line spacing p95") == "pass"


def test_dropped_fixes_share_and_fix_quality_mix():
    sim = realistic_survey(seed=10, n_passes=4, pass_length=6.0, float_fixes=(0.3, 5.0))
    survey = sim.to_survey()
    rng = np.random.default_rng(11)
    dropped = rng.random(len(survey)) < 0.08
    survey.fixes.loc[dropped, ["easting", "northing"]] = np.nan
    survey.fixes["has_fix"] = ~dropped
    correction = correct(survey, "smoother")
    qc = survey_qc(survey, correction)
    assert _value(qc, "readings without a fix") == pytest.approx(dropped.mean(), abs=1e-12)
    assert _status(qc, "readings without a fix") == "fail"  # 8 % > 2 %
    lenient = survey_qc(survey, correction, settings=QCSettings(max_no_fix_share=0.1))
    assert _status(lenient, "readings without a fix") == "pass"
    # the fix-type mix: the simulator's RTK fixed (4) and float (5) codes, counted here
    codes = sim.data["fix_quality"].to_numpy()
    assert _value(qc, "fix type RTK float") == pytest.approx(np.mean(codes == 5))
    assert _value(qc, "fix type RTK fixed") == pytest.approx(np.mean(codes == 4))
    assert _value(qc, "HDOP median") == 1.0
    assert _status(qc, "receiver sigma median") == "not measured"


def test_a_distance_triggered_survey_without_time_has_no_speed():
    sim, survey, correction = _straight(seed=12, n_passes=3, pass_length=6.0, step=0.08)
    fixes = survey.fixes.drop(columns=["time"])
    untimed = Survey(fixes, table=survey.table.drop(columns=["time"]), crs=survey.crs)
    qc = survey_qc(untimed, correct(untimed, "smoother"))
    for check in ("speed median", "speed p95"):
        assert _status(qc, check) == "not measured"
        assert "no time" in _figures(qc).loc[check, "note"]
    assert _value(qc, "along-track spacing median") == pytest.approx(0.08, rel=0.05)


@pytest.mark.parametrize("margin", [-1e-9, 1e-9])
def test_pass_fail_flips_at_each_threshold(margin):
    sim, survey, correction = _straight(seed=13, n_passes=3, pass_length=6.0)
    qc = survey_qc(survey, correction)
    p95 = _value(qc, "along-track spacing p95")
    speed = _value(qc, "speed p95")
    line = _value(qc, "line spacing p95")
    settings = QCSettings(max_sample_spacing_m=p95 + margin, max_speed_m_s=speed + margin)
    flipped = survey_qc(survey, correction, settings=settings, footprint=line + margin)
    expected = "pass" if margin > 0 else "fail"
    assert _status(flipped, "along-track spacing p95") == expected
    assert _status(flipped, "speed p95") == expected
    assert _status(flipped, "line spacing p95") == expected
    assert len(flipped.failure_lines()) == len(flipped.failed)


def test_run_parameters_and_noise_are_the_corrections_and_process_own():
    sim = realistic_survey(seed=14, n_passes=4, pass_length=6.0, targets=None)
    survey = sim.to_survey()
    correction = correct(survey, "smoother", antenna_height=1.0, lag=0.2)
    qc = survey_qc(
        survey, correction, noise={"EM61": 0.7}, settings=QCSettings(max_noise={"EM61": 0.5})
    )
    figures = _figures(qc)
    assert figures.loc["latency", "value"] == 0.2
    assert figures.loc["latency", "source"] == "given"
    assert figures.loc["mast height", "value"] == 1.0
    assert figures.loc["mast height", "source"] == "given"
    error = correction.parameters.get("position_error_m")
    if error is None:
        assert figures.loc["residual position error", "status"] == "not measured"
    else:
        assert figures.loc["residual position error", "value"] == error
        assert (
            figures.loc["residual position error", "source"]
            == correction.parameters["position_error_source"]
        )
    assert figures.loc["noise EM61", "value"] == 0.7
    assert figures.loc["noise EM61", "status"] == "fail"


def test_noise_is_measured_as_process_measures_it():
    from processing.anomalies import levelled_readings
    from processing.simulation import DEFAULT_TARGETS

    sim = realistic_survey(seed=15, n_passes=4, pass_length=6.0, targets=DEFAULT_TARGETS)
    survey = sim.to_survey()
    correction = correct(survey, "smoother")
    qc = survey_qc(survey, correction, channels={"EM61": "mV", "MAG": "nT"})
    for channel in ("EM61", "MAG"):
        expected = levelled_readings(survey, correction.easting, correction.northing, channel)[1]
        assert _value(qc, f"noise {channel}") == expected
        assert _status(qc, f"noise {channel}") == "info"  # no objective given


def test_qc_record_reads_back_from_a_real_geopackage(tmp_path):
    sim, survey, correction = _straight(seed=16, n_passes=3, pass_length=5.0)
    qc = survey_qc(survey, correction)
    out = write_geopackage(tmp_path / "qc.gpkg", survey, correction, qc=qc, cog=False)
    back = read_geopackage(out).metadata
    assert back["qc"] == qc.record()
    assert back["qc"]["settings"]["max_sample_spacing_m"] == 0.25
    assert [f["check"] for f in back["qc"]["figures"]] == qc.table["check"].tolist()
    assert "parameters" in back


def test_settings_file(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text("max_speed_m_s = 1.0\nmax_no_fix_share = 0.05\n[max_noise]\nEM61 = 2\n")
    settings = read_qc_settings(good)
    assert settings == QCSettings(max_speed_m_s=1.0, max_no_fix_share=0.05, max_noise={"EM61": 2})
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("max_sped_m_s = 1.0\n")
    with pytest.raises(SurveyError, match=r"unknown.toml: unknown QC setting 'max_sped_m_s'.*Fix"):
        read_qc_settings(unknown)
    bad = tmp_path / "bad.toml"
    bad.write_text("max_share_over_spacing = 3\n")
    with pytest.raises(SurveyError, match=r"bad.toml: .*max_share_over_spacing must lie in"):
        read_qc_settings(bad)
    text = tmp_path / "text.toml"
    text.write_text('max_speed_m_s = "fast"\n')
    with pytest.raises(SurveyError, match="max_speed_m_s must be a number"):
        read_qc_settings(text)
    broken = tmp_path / "broken.toml"
    broken.write_text("max_speed_m_s = = 1\n")
    with pytest.raises(SurveyError, match="not a valid TOML file"):
        read_qc_settings(broken)
    with pytest.raises(ValueRangeError, match="max_noise"):
        QCSettings(max_noise={"EM61": -1.0})


def test_real_em31_walk_gets_sensible_qc():
    survey = read_survey(REAL / "geonics_em31_sea_ice" / "041118A.R31")
    correction = correct(survey)
    qc = survey_qc(survey, correction, channels={survey.channels[0]: "mS/m"})
    assert set(qc.table["status"]) <= {"pass", "fail", "info", "not measured"}
    # a walk with the GPS at about 1 Hz: around a metre between positioned readings
    median = _value(qc, "along-track spacing median")
    assert 0.3 < median < 3.0
    speed = _value(qc, "speed median")
    assert 0.3 < speed < 3.0  # walking pace (m/s)
    assert 0.0 <= _value(qc, "readings without a fix") < 1.0
    quality = survey.get("fix_quality")
    assert _value(qc, "fix type GPS") == pytest.approx(np.mean(quality == 1))
    hdop = np.asarray(survey.get("hdop"), float)
    assert _value(qc, "HDOP median") == pytest.approx(np.nanmedian(hdop[hdop > 0]))


def test_real_rtk_pos_receiver_sigmas():
    path = REAL / "format_samples_geohammer" / "ValidEmlidUtc.pos"
    survey = read_survey(path)
    qc = survey_qc(survey, correct(survey))
    # the file's own sde/sdn columns, read here with pandas
    table = pd.read_csv(path, comment="%", sep=r"\s+", header=None)
    sdn, sde = table[7].to_numpy(float), table[8].to_numpy(float)
    sigma = np.sqrt((sde**2 + sdn**2) / 2)
    assert _value(qc, "receiver sigma median") == pytest.approx(np.median(sigma), rel=1e-6)
    assert _status(qc, "receiver sigma p95") == "fail"  # 0.3-0.8 m while converging
