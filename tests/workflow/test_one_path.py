"""One anomaly-fitting path: the Workbench panels and ``cartgps process`` give one answer.

The panels (load, segment, filters, grid, fit) and
:func:`processing.workflow.process_survey` run on the example survey with the same
parameters; the EMI grid must agree to 1e-6 of its range and every fit to 1 cm.
"""

import numpy as np
import pytest
from _helpers import ROOT

from cartgps_widgets.models import WorkbenchModel
from processing import read_survey
from processing.workflow import process_survey

EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
PARAMETERS = dict(
    crs="EPSG:32616",
    method="imu",
    emi_channel="EM61",
    mag_channel="MAG",
    field_inclination=65.0,
    field_declination=2.0,
    antenna_height=1.2,
)


@pytest.fixture(scope="module")
def both():
    """(Workbench model after fitting, process_survey result) on the example survey."""
    wb = WorkbenchModel(**PARAMETERS)
    wb.loader.path = str(EXAMPLE)
    wb.loader.load()
    wb.segmentation.run()
    wb.filters.apply()
    wb.gridding.channel = "EM61"
    wb.gridding.run()
    wb.dipoles.run()
    options = {k: v for k, v in PARAMETERS.items() if k != "crs"}
    result = process_survey(read_survey(EXAMPLE, crs=PARAMETERS["crs"]), **options)
    return wb, result


@pytest.mark.slow
def test_emi_grid_is_the_pipelines(both):
    wb, result = both
    panel, pipeline = wb.shared.grids["EM61"], result.grids["EM61"]
    assert panel.shape == pipeline.shape and panel.bounds == pipeline.bounds
    np.testing.assert_array_equal(np.isnan(panel.values), np.isnan(pipeline.values))
    finite = np.isfinite(pipeline.values)
    span = np.ptp(pipeline.values[finite])
    assert np.max(np.abs(panel.values[finite] - pipeline.values[finite])) <= 1e-6 * span


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["emi", "mag"])
def test_fits_are_the_pipelines(both, kind):
    wb, result = both
    panel = wb.shared.fits[wb.shared.fits.kind == kind]
    pipeline = result.fits[result.fits.kind == kind]
    assert len(pipeline) > 0 and len(panel) == len(pipeline)
    for name in ("target_easting", "target_northing", "depth"):
        a = np.sort(panel[name].to_numpy(float))
        b = np.sort(pipeline[name].to_numpy(float))
        np.testing.assert_allclose(a, b, rtol=0, atol=0.01, err_msg=name)
    # matched fit by fit: each pipeline fit has a panel fit within 1 cm in 3-D
    pe = panel[["target_easting", "target_northing", "depth"]].to_numpy(float)
    for fit in pipeline[["target_easting", "target_northing", "depth"]].to_numpy(float):
        assert np.min(np.linalg.norm(pe - fit, axis=1)) <= 0.01
