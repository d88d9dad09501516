import numpy as np
import pytest

from processing import METHODS, SurveyError, correct
from processing.filters import linear_predictive, lowpass


def test_raw_returns_the_recorded_positions(small_survey):
    c = correct(small_survey, "raw")
    np.testing.assert_array_equal(c.easting, small_survey.easting)
    assert len(c) == len(small_survey)


def test_lpf_runs_over_fixes_skipping_rows_without_one(small_survey):
    c = correct(small_survey, "lpf", order=6, window="rectangular")
    ok = small_survey.has_fix
    # rows without a fix stay without one
    assert np.isnan(c.easting[~ok]).all()
    # over the fixes the filter sees one unbroken sequence in recorded order
    np.testing.assert_allclose(c.easting[ok], lowpass(small_survey.easting[ok], 6))
    np.testing.assert_allclose(c.northing[ok], lowpass(small_survey.northing[ok], 6))
    # an interior point equals the plain 7-point mean of its neighbours among the fixes
    e = small_survey.easting[ok]
    assert c.easting[ok][10] == pytest.approx(e[7:14].mean(), abs=1e-9)


def test_linear_predictive_over_fixes(small_survey):
    c = correct(small_survey, "linear-predictive", order=12)
    ok = small_survey.has_fix
    np.testing.assert_allclose(c.easting[ok], linear_predictive(small_survey.easting[ok], 12))
    assert c.parameters["order"] == 12


def test_auto_resolves_to_a_concrete_method(small_survey):
    c = correct(small_survey)
    assert c.method in METHODS and c.method != "auto"
    assert c.parameters["requested_method"] == "auto"


def test_unknown_method_lists_the_choices(small_survey):
    with pytest.raises(SurveyError, match="choose one of auto, raw"):
        correct(small_survey, "kalman-magic")
