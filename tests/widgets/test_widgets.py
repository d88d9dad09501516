"""Panel models headless (the contract APIs on the example survey) and view wiring."""

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _helpers import ROOT

import processing
from cartgps_widgets.models import (
    PANELS,
    DipolesModel,
    FiltersModel,
    LoaderModel,
    WorkbenchModel,
    WorkbenchState,
)
from processing.errors import SurveyError
from processing.motion import MOTION_KINDS

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
REPORT_PARAMETERS = {
    "survey_path",
    "crs",
    "out_dir",
    "method",
    "emi_channel",
    "emi_height",
    "mag_channel",
    "mag_height",
    "field_inclination",
    "field_declination",
    "antenna_height",
    "spacing",
    "lag",
    "lag_distance",
    "qc_settings",
    "footprint",
    "boundary",
    "min_gap_area",
}
EXAMPLE_PARAMS = dict(
    crs="EPSG:32616", antenna_height=1.2, field_inclination=65.0, field_declination=2.0
)


@pytest.fixture(scope="module")
def survey():
    return processing.read_survey(EXAMPLE, crs="EPSG:32616")


@pytest.fixture
def wb(survey):
    """A headless workbench with the example survey already in the shared state."""
    model = WorkbenchModel(**EXAMPLE_PARAMS)
    model.loader.path = str(EXAMPLE)
    model.shared.survey = survey
    return model


def test_models_import_no_ipywidgets():
    code = (
        "import sys, cartgps_widgets.models, cartgps_widgets.plots; "
        "assert 'ipywidgets' not in sys.modules, 'models imported ipywidgets'; "
        "assert 'matplotlib.pyplot' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_loader_load_contract():
    m = LoaderModel()
    m.path, m.crs = str(EXAMPLE), "EPSG:32616"
    survey = m.load()
    assert m.shared.survey is survey
    assert survey.crs.to_epsg() == 32616
    assert m.columns["easting"] == "easting" and m.columns["roll"] == "roll"
    assert "EM61" in m.available_columns and m.previews["EM61"]
    assert "1,417 rows" in m.summary and m.error == "" and not m.busy
    assert m.progress == 1.0
    assert m.get_state() == {"survey_path": str(EXAMPLE), "crs": "EPSG:32616"}


def test_loader_errors_are_shown_not_lost(tmp_path):
    m = LoaderModel(path=str(tmp_path / "missing.csv"))
    with pytest.raises(SurveyError, match="no such file"):
        m.load()
    assert "no such file" in m.error and m.status == "failed"
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n3,4\n")
    m.path = str(bad)
    with pytest.raises(SurveyError):
        m.load()
    assert m.error and m.available_columns == ["a", "b"]  # roles can still be assigned
    assert m.shared.survey is None


def test_loader_upload_and_column_roles(tmp_path):
    text = EXAMPLE.read_text().replace("easting,northing", "E_m,N_m", 1)
    m = LoaderModel(crs="EPSG:32616")
    target = m.set_upload("renamed.csv", text.encode())
    assert Path(m.path) == target and target.read_text() == text
    m.columns = {"easting": "E_m", "northing": "N_m"}
    survey = m.load()
    assert survey.roles["easting"] == "E_m"
    np.testing.assert_allclose(survey.easting[:3], [500119.9943, 500120.0191, 500120.0409])


def test_segmentation_run_and_step(wb):
    seg = wb.segmentation
    assert seg.states is None
    seg.detour_states = 7
    seg.sigma = 0.01
    model = seg.run()
    assert model.detour_states == 7 and model.sigma_ == 0.01
    assert len(seg.states) == len(wb.shared.survey)
    assert set(seg.states) <= set(MOTION_KINDS) | {"no-fix"}
    assert {"forward", "turn"} <= set(seg.states)
    assert wb.shared.motion is model
    seg.index = 160
    assert seg.current_state == seg.states[160]
    assert seg.current_posterior[seg.current_state] == pytest.approx(
        float(seg.posterior.iloc[160][seg.current_state])
    )
    assert sum(seg.current_posterior.values()) == pytest.approx(1.0)
    assert np.hypot(*seg.expected_step) == pytest.approx(model.step_, rel=0.5)
    seg.next()
    assert seg.index == 161
    seg.previous()
    seg.previous()
    assert seg.index == 159
    seg.index = 10**6  # clipped to the last fix
    assert seg.index == len(seg.states) - 1
    assert "fix" in seg.describe_current()


def test_filters_compare_with_truth(wb):
    f = wb.filters
    f.methods = ["raw", "lpf", "imu"]
    results = f.compare()
    assert set(results) == {"raw", "lpf", "imu"}
    # truth beside the survey: the lever-arm correction beats the raw fixes
    assert f.rms_errors["imu"] < f.rms_errors["raw"]
    assert len(f.horizontal_errors()["lpf"]) == len(wb.shared.survey)
    f.method = "lpf"
    c = f.apply()
    assert wb.shared.correction is c and c.method == "lpf"
    with pytest.raises(SurveyError, match="unknown correction method"):
        f.method = "kalman"
    assert f.method == "lpf"


def test_filters_method_failure_is_listed(survey):
    shared = WorkbenchState(survey=survey)
    f = FiltersModel(shared, methods=["raw", "imu"])  # imu without antenna height
    f.compare()
    assert set(f.results) == {"raw"} and "antenna height" in f.method_errors["imu"]


def test_gridding_contract_and_staleness(wb):
    g = wb.gridding
    assert g.channels == ["EM61", "MAG"]
    g.channel, g.spacing = "MAG", 0.2
    grid = g.run()  # no correction yet: the filters panel's method makes one
    assert g.grid is grid and wb.shared.grids["MAG"] is grid
    assert wb.shared.correction is not None and not g.stale
    assert grid.spacing == 0.2 and grid.channel == "MAG"
    assert np.isnan(grid.values).any() and np.isfinite(grid.values).any()
    west, east, south, north = grid.bounds
    assert west < 500120 < east and south < 4400450 < north
    wb.filters.method = "raw"
    wb.filters.apply()  # an upstream change
    assert g.stale and wb.dipoles.stale and wb.export.stale
    g.run()
    assert not g.stale
    with pytest.raises(SurveyError, match="unknown gridding method"):
        g.method = "kriging"


def test_new_survey_clears_results(wb, survey):
    wb.filters.method = "lpf"
    wb.gridding.spacing = 0.25
    wb.gridding.run()
    assert wb.shared.grids
    wb.shared.survey = copy.copy(survey)  # a (re)load: a new Survey object
    assert wb.shared.correction is None and wb.shared.grids == {}
    assert wb.gridding.stale and wb.segmentation.stale


def test_dipoles_find_and_fit_one(wb):
    wb.filters.method = "lpf"
    wb.gridding.spacing = 0.1
    d = wb.dipoles
    assert d.emi_channel == "EM61" and d.mag_channel == "MAG"  # guessed from the names
    d.mag_channel = ""
    anomalies = d.find()
    assert (anomalies.kind == "emi").all() and len(anomalies) >= 3
    d.selection = 0
    seen = []
    d.observe(lambda change: seen.append(change["new"]), names="status")
    fits = d.run()
    assert fits is wb.shared.fits and len(fits) >= 1
    # the panel's progress counts the groups fitted, as the command's bar does
    assert any(" groups fitted" in message for message in seen), seen
    row = anomalies.iloc[0]
    best = fits.iloc[
        np.argmin(np.hypot(fits.target_easting - row.easting, fits.target_northing - row.northing))
    ]
    assert best.depth > 0 and np.isfinite(best.depth_sd)
    assert 0 in d.windows
    e, n, data, model = d.windows[0]
    assert np.corrcoef(data, model)[0, 1] > 0.9


def test_panel_fit_parameters_are_the_anomaly_settings(wb):
    from processing.anomalies import AnomalySettings
    from processing.errors import ValueRangeError

    wb.filters.method = "lpf"
    d, g = wb.dipoles, wb.gridding
    d.mag_channel = ""
    picked = d.find()
    assert d.settings == AnomalySettings() and g.settings == AnomalySettings()
    # the panel refuses what process_survey refuses, with the settings' message
    with pytest.raises(ValueRangeError, match=r"AnomalySettings\.sweeps must be a whole"):
        d.sweeps = 0
    with pytest.raises(ValueRangeError, match=r"AnomalySettings\.spacing must be finite and > 0"):
        g.spacing = -0.1
    assert d.sweeps == AnomalySettings().sweeps and g.spacing == AnomalySettings().spacing
    # a picking setting reaches pick_anomalies: it clears the picks, and a threshold
    # between the two weakest picks' values drops the weakest
    from processing.anomalies import noise_level

    readings = wb.shared.survey.readings("EM61")
    noise = noise_level(readings[np.isfinite(readings) & wb.shared.survey.has_fix])
    weakest, next_weakest = np.sort(picked.value.to_numpy())[:2]
    d.n_sigma = (weakest + next_weakest) / 2 / noise
    assert d.anomalies is None and d.fits is None
    assert d.settings == AnomalySettings(n_sigma=d.n_sigma)
    assert 0 < len(d.find()) < len(picked)


def test_dipoles_need_field_direction(survey):
    d = DipolesModel(WorkbenchState(survey=survey), emi_channel="", mag_channel="MAG")
    with pytest.raises(SurveyError, match="field direction"):
        d.find()
    assert "field direction" in d.error


def test_export_contract(wb, tmp_path):
    wb.filters.method = "lpf"
    wb.gridding.spacing = 0.25
    wb.gridding.run()
    e = wb.export
    e.path = str(tmp_path / "out" / "s.gpkg")
    e.layers = ["grids"]
    out = e.run()
    assert out.is_file() and e.written == str(out) and "wrote" in e.status
    back = processing.io.read_geopackage(out)
    assert back.correction.method == "lpf"
    with pytest.raises(SurveyError):
        e.run()  # exists, no overwrite
    assert e.error
    e.overwrite = True
    e.run()
    assert e.error == ""
    assert e.get_state() == {"out_dir": str(tmp_path / "out")}


def test_get_state_is_the_report_parameters(wb):
    state = wb.get_state()
    assert set(state) == REPORT_PARAMETERS
    for model in wb.models.values():
        assert set(model.get_state()) <= REPORT_PARAMETERS
    assert state["crs"] == "EPSG:32616" and state["antenna_height"] == 1.2
    again = WorkbenchModel(**state)
    assert again.get_state() == state
    with pytest.raises(SurveyError, match="unknown parameters"):
        WorkbenchModel(detour=3)


def test_report_parameters_match_the_notebook():
    from processing.workflow import report_parameters

    assert set(report_parameters()) == REPORT_PARAMETERS


# ---- views ---------------------------------------------------------------------------


@pytest.fixture
def workbench(survey):
    from cartgps_widgets import Workbench

    bench = Workbench(**EXAMPLE_PARAMS)
    bench.loader.model.path = str(EXAMPLE)
    bench.shared.survey = survey
    return bench


def test_workbench_tabs_and_shared_state(workbench):
    from cartgps_widgets.views import TITLES

    assert list(workbench.tabs.titles) == [TITLES[p] for p in PANELS]
    assert workbench.survey is workbench.shared.survey is not None
    for name in PANELS:
        assert getattr(workbench, name).model is getattr(workbench.model, name)
    assert "application/vnd.jupyter.widget-view+json" in workbench._repr_mimebundle_()


def test_workbench_shows_load_errors_inline(tmp_path):
    from cartgps_widgets import Workbench

    bench = Workbench(tmp_path / "none.csv")
    assert "no such file" in bench.loader.error.value and bench.survey is None


def test_loader_view_wiring():
    from cartgps_widgets.views import LoaderView

    view = LoaderView(LoaderModel())
    view.path.value = str(EXAMPLE)
    view.crs.value = "EPSG:32616"
    assert view.model.path == str(EXAMPLE) and view.model.crs == "EPSG:32616"
    view.load_button.click()
    assert view.model.shared.survey is not None and view.model.error == ""
    assert view.roles["easting"].value == "easting"
    assert view.map.value[:4] == b"\x89PNG"
    view.roles["line"].value = "EM61"
    assert view.model.columns["line"] == "EM61"
    view.path.value = "/nonexistent.csv"
    view.load_button.click()  # the exception is swallowed by on_click: assert on state
    assert "no such file" in view.error.value


def test_segmentation_view_wiring(workbench):
    view = workbench.segmentation
    view.detour_states.value = 7
    view.sigma.value = "0.012"
    assert view.model.detour_states == 7 and view.model.sigma == 0.012
    view.sigma.value = ""
    assert view.model.sigma is None
    view.run_button.click()
    assert view.model.states is not None
    assert view.slider.max == len(workbench.survey) - 1 == view.play.max
    view.next_button.click()
    assert view.model.index == 1 and view.slider.value == 1 and view.play.value == 1
    view.slider.value = 200
    assert view.model.index == 200 and view.play.value == 200
    assert "fix 200 of" in view.current.value
    assert view.step_image.value[:4] == b"\x89PNG" and view.overview.value[:4] == b"\x89PNG"


def test_filters_gridding_dipoles_export_views(workbench, tmp_path):
    f = workbench.filters
    f.methods.value = ("raw", "lpf")
    assert f.model.methods == ["raw", "lpf"]
    f.compare_button.click()
    assert set(f.model.results) == {"raw", "lpf"}
    assert f.tracks.value[:4] == b"\x89PNG" and f.errors.value[:4] == b"\x89PNG"
    f.method.value = "lpf"
    f.apply_button.click()
    assert workbench.correction.method == "lpf"

    g = workbench.gridding
    g.channel.value = "EM61"
    g.spacing.value = 0.2
    g.max_distance.value = "0.4"
    assert (g.model.channel, g.model.spacing, g.model.max_distance) == ("EM61", 0.2, 0.4)
    g.run_button.click()
    assert workbench.grids["EM61"].spacing == 0.2 and g.image.value[:4] == b"\x89PNG"

    d = workbench.dipoles
    d.mag_channel.value = ""
    d.emi_height.value = 0.45
    assert d.model.mag_channel == "" and d.model.emi_height == 0.45
    d.find_button.click()
    assert len(d.selection.options) == len(d.model.anomalies) + 1
    d.selection.value = 0
    assert d.model.selection == 0
    d.fit_button.click()
    assert workbench.fits is not None and len(workbench.fits) >= 1
    assert "target_easting" in d.fits.value and len(d.images.children) == 1

    e = workbench.export
    e.path.value = str(tmp_path / "w.gpkg")
    e.layers.value = ("grids", "dipole_fits")
    e.overwrite.value = True
    assert e.model.layers == ["grids", "dipole_fits"] and e.model.overwrite
    e.run_button.click()
    assert (tmp_path / "w.gpkg").is_file() and "wrote" in e.status.value


# ---- receiver latency in the panels ---------------------------------------------------


@pytest.fixture(scope="module")
def late_sim():
    from processing.simulation import DEFAULT_TARGETS, Terrain, inject_latency, realistic_survey

    # lines running north-east over a cross slope, chosen before the panel was run on it
    sim = realistic_survey(
        targets=DEFAULT_TARGETS, seed=1001, azimuth=45.0, terrain=Terrain(grade_across=0.01)
    )
    return sim, inject_latency(sim, 0.25).to_survey()


def _rms_to(truth, c):
    return float(np.sqrt(np.nanmean((c.easting - truth[0]) ** 2 + (c.northing - truth[1]) ** 2)))


def test_filters_estimate_lag_fills_it_and_the_later_panels_use_it(late_sim, tmp_path):
    sim, late = late_sim
    wb = WorkbenchModel()
    wb.shared.survey = late
    f = wb.filters
    f.method = "raw"
    assert f.lag is None and f.lag_channels() == ["EM61", "MAG"]
    estimate = f.estimate_lag()
    assert estimate.estimated and f.lag_distance is None
    # the field holds the lag the correction applies: the estimate refined on its track
    channels = ["EM61", "MAG"]
    refined = processing.workflow.correct_with_latency(late, "raw", channels, estimate=estimate)[1]
    assert refined["latency_refined"] and refined["latency_first_estimate_s"] == estimate.lag_s
    assert f.lag == refined["latency_s"]
    assert abs(f.lag - 0.25) <= 0.03, (f.lag, f.lag_interval)
    low, high = f.lag_interval
    assert 0 < low <= f.lag <= high and "estimated" in f.status
    c = f.apply()
    assert c.parameters["latency_source"] == "estimated" and c.parameters["latency_s"] == f.lag
    assert f.latency["latency_interval_s"] == [low, high]
    # the positions are the survey's re-timed by that lag, closer to the true antenna track
    given = processing.correct(late, "raw", lag=f.lag)
    np.testing.assert_array_equal(c.easting, given.easting)
    truth = (sim.truth["antenna_easting"].to_numpy(), sim.truth["antenna_northing"].to_numpy())
    assert _rms_to(truth, c) < 0.5 * _rms_to(truth, processing.correct(late, "raw"))
    # the later panels use them: a grid, and the export records the lag
    wb.gridding.channel, wb.gridding.spacing = "EM61", 0.2
    wb.gridding.run()
    assert wb.shared.correction is c
    e = wb.export
    assert "estimated" in e.latency and f"{f.lag:.3f} s" in e.latency
    e.path = str(tmp_path / "late.gpkg")
    out = e.run()
    back = processing.io.read_geopackage(out)
    assert back.correction.parameters["latency_s"] == pytest.approx(f.lag)
    assert back.correction.parameters["latency_source"] == "estimated"
    assert wb.get_state()["lag"] == f.lag
    # a lag typed in is given; 0 turns it off
    f.lag = 0.3
    assert f.lag_interval is None
    assert f.apply().parameters["latency_source"] == "given"
    f.lag = 0.0
    off = f.apply()
    assert off.parameters["latency_s"] == 0.0
    np.testing.assert_array_equal(off.easting, late.easting)
    with pytest.raises(SurveyError, match="--lag"):
        f.lag = 9.0
        f.apply()
    assert "--lag" in f.error


def test_filters_lag_unset_is_estimated_as_the_report_does(late_sim, survey):
    _, late = late_sim
    f = FiltersModel(WorkbenchState(survey=late), method="raw")
    c = f.apply()  # no lag set: estimated now, applied since significant
    assert c.parameters["latency_source"] == "estimated" and f.lag is None
    # that estimate, refined on the corrected track as cartgps process refines it
    assert f.lag_estimate is not None and c.parameters["latency_refined"]
    assert c.parameters["latency_first_estimate_s"] == f.lag_estimate.lag_s
    assert c.parameters["latency_s"] == pytest.approx(
        f.lag_estimate.lag_s + c.parameters["latency_residual_s"]
    )
    # the example survey shows no significant lag: none applied, and why
    f.shared.survey = survey
    assert f.lag_estimate is None and f.latency == {}
    c = f.apply()
    assert c.parameters["latency_source"] == "none" and "not significant" in f.status
    np.testing.assert_array_equal(c.easting, processing.correct(survey, "raw").easting)


def test_a_filled_lag_goes_with_its_survey(late_sim, survey):
    _, late = late_sim
    f = FiltersModel(WorkbenchState(survey=late))
    f.estimate_lag()
    assert f.lag is not None
    f.shared.survey = survey
    assert f.lag is None and f.lag_interval is None
    f.lag = 0.1  # typed in: a setting, kept for the next survey
    f.shared.survey = late
    assert f.lag == 0.1


def test_filters_view_lag_controls(late_sim):
    from cartgps_widgets import Workbench

    _, late = late_sim
    bench = Workbench()
    bench.shared.survey = late
    f = bench.filters
    f.method.value = "raw"
    f.estimate_button.click()
    assert f.model.lag is not None and f.lag.value == f"{f.model.lag:g}"
    assert "95 % interval" in f.lag_interval.value and f.lag_curve.value[:4] == b"\x89PNG"
    f.apply_button.click()
    assert "estimated" in f.latency.value and bench.correction.parameters["latency_s"] > 0
    assert "estimated" in bench.export.latency.value
    f.lag.value = "0"
    assert f.model.lag == 0.0 and f.lag_interval.value == ""
    f.apply_button.click()
    assert "0.000 s, given" in f.latency.value
    f.lag.value = ""
    assert f.model.lag is None
