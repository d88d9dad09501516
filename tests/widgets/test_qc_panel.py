"""The QC panel: its model (headless) gives the figures survey_qc gives, and its view draws them."""

import pandas as pd
import pytest
from _helpers import ROOT

from cartgps_widgets.models import LoaderModel, QCModel, WorkbenchModel
from processing import correct
from processing.anomalies import QCSettings, survey_qc
from processing.errors import SurveyError

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"


@pytest.fixture(scope="module")
def shared():
    loader = LoaderModel(path=str(EXAMPLE), crs="EPSG:32616")
    loader.load()
    loader.shared.correction = correct(loader.shared.survey, "smoother")
    return loader.shared


def test_model_gives_survey_qc_and_follows_its_footprint_and_settings(shared, tmp_path):
    model = QCModel(shared, footprint=1.0)
    qc = model.run()
    expected = survey_qc(shared.survey, shared.correction, footprint=1.0)
    pd.testing.assert_frame_equal(qc.table, expected.table)
    line = qc.table.set_index("check").loc["line spacing median", "value"]
    model.footprint = 0.9 * line  # under the measured line spacing: that check now fails
    model.run()
    assert model.table.set_index("check").loc["line spacing median", "status"] == "fail"
    assert any(f.startswith("QC fail: line spacing median") for f in model.failures)
    settings = tmp_path / "qc.toml"
    settings.write_text("max_speed_m_s = 0.2\n")
    model.settings_path = str(settings)
    model.run()
    assert model.qc.settings == QCSettings(max_speed_m_s=0.2)
    assert model.table.set_index("check").loc["speed median", "status"] == "fail"
    settings.write_text("max_sped = 1\n")
    with pytest.raises(SurveyError, match="unknown QC setting"):
        model.run()
    assert "unknown QC setting" in model.error
    with pytest.raises(SurveyError, match="footprint"):
        model.footprint = 0.0


def test_model_is_stale_when_the_correction_changes(shared):
    model = QCModel(shared)
    model.run()
    assert not model.stale
    shared.correction = correct(shared.survey, "lpf")
    assert model.stale


def test_workbench_has_a_qc_tab_whose_view_draws_the_table_and_histogram(shared):
    from cartgps_widgets.views import QCView

    assert "qc" in WorkbenchModel().models
    view = QCView(QCModel(shared))
    view.footprint.value = "0.4"  # a text box: empty is the instrument's footprint
    view.run_button.click()
    assert view.model.footprint == 0.4
    assert "along-track spacing median" in view.table.value
    assert view.histogram.value[:4] == b"\x89PNG"
