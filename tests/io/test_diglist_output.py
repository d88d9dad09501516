"""`cartgps process` hands over the dig list: the `targets` layer and `<stem>_diglist.csv`."""

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pyogrio
import pytest

from processing.anomalies import DIGLIST_COLUMNS
from processing.simulation import BuriedTarget, realistic_survey

TARGETS = (
    BuriedTarget(1.5, 0.75, 0.5, 8.0, 40.0, 0.0, 30.0, 0.5),
    BuriedTarget(3.5, 1.75, 0.4, 6.0, 30.0, -30.0, 100.0, 0.4),
)


def _process(src, out, *extra):
    args = [sys.executable, "-m", "processing.cli", "process", str(src), "--crs", "EPSG:32633",
            "--emi-channel", "EM61", "--mag-channel", "MAG", "--field-inclination", "65",
            "--field-declination", "2", "--out", str(out), *extra]  # fmt: skip
    env = {**os.environ, "TQDM_DISABLE": "1"}
    return subprocess.run(args, capture_output=True, text=True, env=env)


@pytest.fixture(scope="module")
def processed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("diglist")
    sim = realistic_survey(
        sigma2=1e-5, seed=23, azimuth=200.0, origin=(431200.0, 5010300.0), targets=TARGETS
    )
    src = folder / "survey.csv"
    sim.data.to_csv(src, index=False)
    run = _process(src, folder / "survey.gpkg")
    assert run.returncode == 0, run.stderr
    return folder, src, sim, run


@pytest.mark.slow
def test_targets_layer_and_csv_agree_and_place_the_targets(processed):
    from pyproj import Transformer

    folder, _, sim, run = processed
    assert "targets; wrote" in run.stdout
    layer = pyogrio.read_dataframe(folder / "survey.gpkg", layer="targets")
    csv = pd.read_csv(folder / "survey_diglist.csv")
    assert list(csv.columns) == list(DIGLIST_COLUMNS)  # plain header, no index column
    assert len(csv) == len(layer) >= 2
    assert csv["rank"].tolist() == list(range(1, len(csv) + 1))
    assert csv.target_id.is_unique and (csv.crs == "EPSG:32633").all()
    np.testing.assert_allclose(layer.geometry.x, csv.easting_m)
    np.testing.assert_allclose(layer.geometry.y, csv.northing_m)
    assert layer.target_id.tolist() == csv.target_id.tolist()
    lon, lat = Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True).transform(
        csv.easting_m.to_numpy(), csv.northing_m.to_numpy()
    )
    np.testing.assert_allclose(csv.latitude, lat, atol=1e-9)
    np.testing.assert_allclose(csv.longitude, lon, atol=1e-9)
    # each true target within its nearest row's radius (2 shallow, strong targets)
    for t in sim.targets.itertuples():
        d = np.hypot(csv.easting_m - t.target_easting, csv.northing_m - t.target_northing)
        assert d.min() <= csv.radius_95_m[d.idxmin()] <= 0.3


@pytest.mark.slow
def test_an_existing_dig_list_is_refused_without_overwrite(processed, tmp_path):
    folder, src, _, _ = processed
    out = tmp_path / "again.gpkg"
    (tmp_path / "again_diglist.csv").write_text("keep me\n")
    run = _process(src, out)
    assert run.returncode == 2 and "dig list" in run.stderr and "--overwrite" in run.stderr
    assert not out.exists() and (tmp_path / "again_diglist.csv").read_text() == "keep me\n"


def test_no_dig_list_when_the_run_fails_on_bad_input(tmp_path):
    sim = realistic_survey(sigma2=1e-5, seed=3, targets=TARGETS)
    src = tmp_path / "survey.csv"
    sim.data.drop(columns=["MAG"]).to_csv(src, index=False)
    run = _process(src, tmp_path / "survey.gpkg")
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["survey.csv"]
