import json
import sqlite3

import numpy as np
import pandas as pd
import pyogrio
import pytest

from processing import OutputError, correct, write_geopackage
from processing.io import FIXES_COLUMNS, GPKG_VERSION, read_provenance


def test_fixes_layer_round_trip(small_survey, tmp_path):
    c = correct(small_survey, "lpf")
    out = write_geopackage(tmp_path / "s.gpkg", small_survey, c)
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert list(back.columns[: len(FIXES_COLUMNS)]) == list(FIXES_COLUMNS)
    assert len(back) == len(small_survey)
    np.testing.assert_array_equal(back["fix_id"], np.arange(len(small_survey)))
    np.testing.assert_allclose(back["easting"], c.easting, equal_nan=True)
    np.testing.assert_allclose(back["easting_raw"], small_survey.easting, equal_nan=True)
    # carried columns unchanged; the coordinate columns travel as *_raw
    pd.testing.assert_series_equal(back["EM61"], small_survey.table["EM61"])
    assert back["Operator"].tolist() == small_survey.table["Operator"].tolist()
    assert back["Count"].tolist() == small_survey.table["Count"].tolist()
    assert "Easting" not in back.columns
    # rows without a fix are kept, flagged and have no geometry
    assert (~back["has_fix"]).sum() == 2
    assert back.geometry[~back["has_fix"]].isna().all()
    np.testing.assert_allclose(back.geometry[back["has_fix"]].x, c.easting[small_survey.has_fix])
    assert back.crs.to_epsg() == 32616


def test_geopackage_version_and_provenance(small_survey, tmp_path):
    out = write_geopackage(tmp_path / "s.gpkg", small_survey, correct(small_survey, "lpf"))
    with sqlite3.connect(out) as db:
        (application_id,) = db.execute("PRAGMA application_id").fetchone()
        (user_version,) = db.execute("PRAGMA user_version").fetchone()
    assert application_id == 0x47504B47  # 'GPKG'
    assert user_version == 10200 and GPKG_VERSION == "1.2"
    meta = read_provenance(out)  # its own table: GDAL metadata would leave a .aux.xml
    assert json.loads(meta["parameters"])["order"] == 6
    assert json.loads(meta["column_mapping"])["Easting"] == "easting_raw"


def test_case_insensitive_collisions_get_a_suffix(small_survey, tmp_path):
    small_survey.table["EASTING"] = 1.0  # collides with the layer's easting
    small_survey.table["fid"] = 2  # GDAL's own primary key name
    out = write_geopackage(tmp_path / "s.gpkg", small_survey, correct(small_survey, "raw"))
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert "EASTING_input" in back.columns and "fid_input" in back.columns
    meta = read_provenance(out)
    mapping = json.loads(meta["column_mapping"])
    assert mapping["EASTING"] == "EASTING_input"


def test_refuses_to_overwrite_without_permission(small_survey, tmp_path):
    out = tmp_path / "s.gpkg"
    write_geopackage(out, small_survey, correct(small_survey, "raw"))
    before = out.read_bytes()
    with pytest.raises(OutputError, match="--overwrite"):
        write_geopackage(out, small_survey, correct(small_survey, "lpf"))
    assert out.read_bytes() == before
    write_geopackage(out, small_survey, correct(small_survey, "lpf"), overwrite=True)
    assert not list(tmp_path.glob(".*partial*"))


def test_refuses_to_write_over_its_input(small_survey, tmp_path):
    src = tmp_path / "input.gpkg"
    src.write_bytes(b"pretend survey")
    small_survey.source = src
    with pytest.raises(OutputError, match="never writes over its input"):
        write_geopackage(src, small_survey, correct(small_survey, "raw"), overwrite=True)
    assert src.read_bytes() == b"pretend survey"


def test_interrupted_write_leaves_old_file(small_survey, tmp_path, monkeypatch):
    out = tmp_path / "s.gpkg"
    write_geopackage(out, small_survey, correct(small_survey, "raw"))
    before = out.read_bytes()

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pyogrio, "write_dataframe", boom)
    with pytest.raises(KeyboardInterrupt):
        write_geopackage(out, small_survey, correct(small_survey, "lpf"), overwrite=True)
    assert out.read_bytes() == before
    assert not list(tmp_path.glob(".*partial*"))


def test_debian_gdal_36_reads_it_without_warnings(small_survey, tmp_path):
    """QGIS 3.22 LTR runs on Debian's GDAL 3.6, which warns on GeoPackage 1.4 files."""
    import subprocess

    out = write_geopackage(tmp_path / "s.gpkg", small_survey, correct(small_survey, "lpf"))
    version = subprocess.run(
        ["/usr/bin/ogrinfo", "--version"], capture_output=True, text=True, check=True
    ).stdout
    assert version.startswith("GDAL 3.6"), version
    run = subprocess.run(
        ["/usr/bin/ogrinfo", "-al", "-so", str(out)], capture_output=True, text=True, check=True
    )
    text = run.stdout + run.stderr
    assert "using driver `GPKG' successful" in text
    assert "Feature Count: 40" in text
    assert "Warning" not in text and "partially supported" not in text, text
