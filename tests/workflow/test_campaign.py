import os
import subprocess
import sys

import numpy as np
import pyogrio
import pytest
import shapely

from processing import SurveyError
from processing.simulation import realistic_survey
from processing.workflow import INDEX_NAME, expand_surveys, process_campaign


@pytest.fixture(scope="module")
def survey_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    for seed, origin in (
        (1, (500000.0, 4400000.0)),
        (2, (500020.0, 4400000.0)),
        (3, (500040.0, 4400010.0)),
    ):
        sim = realistic_survey(sigma2=1e-5, seed=seed, origin=origin, azimuth=30.0 * seed)
        sim.data.to_csv(folder / f"field_{seed}.csv", index=False)
    return folder


def test_expand_surveys_takes_files_folders_and_globs(survey_folder):
    by_folder = expand_surveys([survey_folder])
    by_glob = expand_surveys([str(survey_folder / "field_*.csv")])
    assert [p.name for p in by_folder] == ["field_1.csv", "field_2.csv", "field_3.csv"]
    assert by_glob == by_folder
    with pytest.raises(SurveyError, match="matches no file"):
        expand_surveys([str(survey_folder / "nothing_*.csv")])


def test_campaign_writes_one_geopackage_each_and_an_index(survey_folder, tmp_path):
    campaign = process_campaign(
        [survey_folder], tmp_path / "out", crs="EPSG:32616", progress=False, scheduler="sync"
    )
    out = tmp_path / "out"
    assert sorted(p.name for p in out.glob("*.gpkg")) == sorted(
        ["field_1.gpkg", "field_2.gpkg", "field_3.gpkg", INDEX_NAME]
    )
    index = pyogrio.read_dataframe(out / INDEX_NAME, layer="surveys")
    assert len(index) == 3 and index.crs.to_epsg() == 32616
    assert (index["error"] == "").all() and (index["n_fixes"] == 705).all()
    for row in index.itertuples():
        fixes = pyogrio.read_dataframe(row.geopackage, layer="fixes")
        inside = shapely.contains_xy(row.geometry, fixes["easting"], fixes["northing"])
        assert inside.mean() > 0.99  # the footprint covers the corrected track
    assert campaign.summary["track_length_m"].gt(30).all()


def test_campaign_keeps_going_past_a_bad_survey(survey_folder, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    env = {**os.environ, "TQDM_DISABLE": "1"}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "processing.cli",
            "process",
            str(survey_folder / "field_1.csv"),
            str(bad),
            "--crs",
            "EPSG:32616",
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "bad.csv" in run.stderr and "Fix:" in run.stderr
    index = pyogrio.read_dataframe(tmp_path / "out" / INDEX_NAME, layer="surveys")
    assert index.set_index("survey").loc[str(bad), "error"].startswith(str(bad))
    assert not (tmp_path / "out" / "bad.gpkg").exists()
    assert (tmp_path / "out" / "field_1.gpkg").exists()


def test_campaign_results_do_not_depend_on_the_scheduler(survey_folder, tmp_path):
    a = process_campaign(
        [survey_folder], tmp_path / "a", crs="EPSG:32616", progress=False, scheduler="sync"
    )
    b = process_campaign([survey_folder], tmp_path / "b", crs="EPSG:32616", progress=False)
    cols = ["n_fixes", "track_length_m", "median_shift_m", "method"]
    assert a.summary[cols].equals(b.summary[cols])
    fa = pyogrio.read_dataframe(tmp_path / "a" / "field_2.gpkg", layer="fixes")
    fb = pyogrio.read_dataframe(tmp_path / "b" / "field_2.gpkg", layer="fixes")
    np.testing.assert_array_equal(fa["easting"], fb["easting"])
