"""Hostile values and CRSs through the ``cartgps`` command (issue 13, section 3).

Each input is either read correctly, every row and value intact, or refused with
exit status 2 and one message naming the file, the line or column, the rule and
the fix: no traceback, nothing written.
"""

import numpy as np
import pandas as pd
import pyogrio
import pyproj
import pytest
from _helpers import REAL

from processing.cli import main
from processing.io import read_survey


def lawnmower(n_lines=4, per_line=30, spacing=0.5, step=0.1):
    """A small survey on a UTM 16N site: lines along easting, ``spacing`` m apart."""
    rng = np.random.default_rng(5)
    east, north, line = [], [], []
    for k in range(n_lines):
        along = step * np.arange(per_line)
        east.append(500000.0 + (along if k % 2 == 0 else along[::-1]))
        north.append(np.full(per_line, 4100000.0 + spacing * k))
        line.append([f"L{k + 1}"] * per_line)
    n = n_lines * per_line
    return pd.DataFrame(
        {
            "Easting": np.concatenate(east).round(3),
            "Northing": np.concatenate(north).round(3),
            "Time": (0.1 * np.arange(n)).round(1),
            "Line": np.concatenate(line),
            "EM61": (10.0 + rng.normal(0.0, 0.5, n)).round(3),
        }
    )


def refused(capsys, argv, *words):
    """Run the command; check exit 2, one message, no traceback, no output; return it."""
    out = argv[argv.index("--out") + 1]
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    messages = [ln for ln in err.splitlines() if "error:" in ln]
    assert len(messages) == 1, err
    assert "Fix:" in messages[0] and err.count("Fix:") == 1
    for word in words:
        assert word in messages[0], messages[0]
    assert not out.exists()
    assert not list(out.parent.glob(f"*{out.name}*partial*"))
    return messages[0]


def accepted(capsys, argv):
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert "Traceback" not in captured.err


# --------------------------------------------------------------------------- 1. blank line cells


def test_blank_line_cells_keep_their_rows_as_no_named_line(tmp_path, capsys):
    frame = lawnmower()
    frame.loc[[3, 31, 32, 100], "Line"] = None  # turns logged without a line label
    path = tmp_path / "blank_line.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, "--method", "lpf", "--out", out])
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert len(fixes) == len(frame)  # every row kept
    assert fixes["has_fix"].all()  # a blank line label does not void the fix
    np.testing.assert_allclose(fixes["easting_raw"], frame["Easting"])
    tracks = pyogrio.read_dataframe(out, layer="track_raw")
    counts = dict(zip(tracks["line"], tracks["n_fixes"], strict=True))
    # the unlabelled rows form the line "" (no named line); the named lines keep the rest
    assert counts == {"L1": 29, "": 4, "L2": 28, "L3": 30, "L4": 29}
    survey = read_survey(path)
    assert survey.get("line")[[3, 31, 32, 100]].tolist() == ["", "", "", ""]
    assert survey.table["Line"].isna().sum() == 4  # the input column is carried as read


def test_blank_cells_in_a_numeric_line_column(tmp_path, capsys):
    frame = lawnmower()
    frame["Line"] = frame["Line"].str[1:].astype(int).astype(object)
    frame.loc[[0, 60], "Line"] = None
    path = tmp_path / "numeric_line.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, "--method", "lpf", "--out", out])
    # the two unlabelled rows are isolated: no line of their own, and no crash for it
    tracks = pyogrio.read_dataframe(out, layer="track_raw")
    assert sorted(tracks["line"]) == ["1", "2", "3", "4"]
    assert tracks["n_fixes"].sum() == len(frame) - 2
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert len(fixes) == len(frame) and fixes["has_fix"].all()
    labels = read_survey(path).get("line")
    assert labels[[0, 60]].tolist() == ["", ""] and labels[[1, 30, 119]].tolist() == ["1", "2", "4"]


# --------------------------------------------------------------------------- 2. huge coordinates


def test_coordinate_near_1e300_is_not_a_fix(tmp_path, capsys):
    frame = lawnmower()
    frame["Easting"] = frame["Easting"].astype(object)
    frame.loc[5, "Easting"] = "1e300"
    frame.loc[40, "Northing"] = -1.7e300
    path = tmp_path / "huge.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, "--crs", "EPSG:32616", "--method", "lpf", "--out", out])
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert len(fixes) == len(frame)
    flagged = np.flatnonzero(~fixes["has_fix"].to_numpy(bool)).tolist()
    assert flagged == [5, 40]
    assert fixes.loc[[5, 40], "easting"].isna().all()
    # the raw values travel unchanged
    assert fixes.loc[5, "easting_raw"] == 1e300 and fixes.loc[40, "northing_raw"] == -1.7e300
    # nothing astronomic reaches the corrected track
    good = fixes["has_fix"].to_numpy(bool)
    assert np.abs(fixes.loc[good, "easting"] - 500000.0).max() < 10.0


def test_only_huge_coordinates_is_too_few_fixes(tmp_path, capsys):
    path = tmp_path / "all_huge.csv"
    path.write_text("Easting,Northing,EM61\n1e300,4100000,1\n500000,1e299,2\n500001,4100000,3\n")
    out = tmp_path / "out.gpkg"
    refused(capsys, ["correct", path, "--out", out], "only 1 of 3 rows")


# ----------------------------------------------------------------- 3. inf in time, channels


def test_infinite_time_is_refused_naming_line_and_column(tmp_path, capsys):
    frame = lawnmower()
    frame["Time"] = frame["Time"].astype(object)
    frame.loc[7, "Time"] = "inf"
    path = tmp_path / "time_inf.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    refused(capsys, ["correct", path, "--out", out], "line 9", "column 'Time'", "infinite")


def test_infinite_channel_value_is_refused_before_gridding(tmp_path, capsys):
    frame = lawnmower()
    frame["EM61"] = frame["EM61"].astype(object)
    frame.loc[50, "EM61"] = "-inf"
    path = tmp_path / "channel_inf.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    argv = ["process", path, "--emi-channel", "EM61", "--spacing", "0.25", "--out", out]
    refused(capsys, argv, "line 52", "column 'EM61'", "infinite")


# ----------------------------------------------------------------- 4. coordinates vs --crs


def test_degrees_in_easting_northing_told_utm(tmp_path, capsys):
    frame = lawnmower()
    frame["Easting"] = -87.0 + 1e-6 * np.arange(len(frame))
    frame["Northing"] = 37.0 + 1e-6 * (np.arange(len(frame)) // 30)
    path = tmp_path / "degrees.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    message = refused(
        capsys, ["correct", path, "--crs", "EPSG:32616", "--out", out], "column 'Easting'"
    )
    assert "degrees" in message and "--latitude-col" in message


def test_local_grid_told_utm(tmp_path, capsys):
    frame = lawnmower()
    frame["Easting"] -= 500000.0 - 10.0  # a local site grid, 10 m .. 13 m
    frame["Northing"] -= 4100000.0 - 20.0
    path = tmp_path / "local.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    message = refused(
        capsys, ["correct", path, "--crs", "EPSG:32616", "--out", out], "UTM zone 16N"
    )
    assert "omit --crs" in message and "column 'Easting'" in message
    # the case: a 0..500 m site grid
    frame["Easting"] = np.linspace(0.0, 500.0, len(frame))
    frame["Northing"] = np.linspace(500.0, 0.0, len(frame))
    frame.to_csv(path, index=False)
    refused(capsys, ["correct", path, "--crs", "EPSG:32616", "--out", out], "100-900 km")
    # without --crs the same file is read as the local grid it is
    accepted(capsys, ["correct", path, "--method", "lpf", "--out", out])


def test_local_grid_told_a_southern_utm_zone_by_its_northing(tmp_path, capsys):
    frame = lawnmower()
    frame["Northing"] -= 4100000.0 - 20.0  # easting plausible, northing 20 m: not 16S
    path = tmp_path / "south.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    refused(capsys, ["correct", path, "--crs", "EPSG:32716", "--out", out], "column 'Northing'")


def test_utm_data_with_its_own_zone_is_accepted(tmp_path, capsys):
    frame = lawnmower()
    frame.loc[3, ["Easting", "Northing"]] = np.nan  # rows without a fix do not count
    path = tmp_path / "utm.csv"
    frame.to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, "--crs", "EPSG:32616", "--method", "lpf", "--out", out])


# ----------------------------------------------------------------- 5. zone far from the data


def test_utm_zone_far_from_geographic_data(tmp_path, capsys):
    n = 60
    path = tmp_path / "geo.csv"
    pd.DataFrame(
        {
            "Latitude": 37.0 + 1e-6 * np.arange(n),
            "Longitude": -87.0 + 1e-6 * (np.arange(n) % 7),
            "EM61": np.ones(n),
        }
    ).to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    message = refused(
        capsys,
        ["correct", path, "--crs", "EPSG:32633", "--out", out],
        "UTM zone 33N",
        "EPSG:32616",
        "-87.0",
    )
    assert "Longitude" in message
    # a neighbouring zone is fine: data in zone 17 (at 80.5° W) projected into zone 16
    path.write_text("Latitude,Longitude\n37.0,-80.5\n37.00001,-80.5\n37.00002,-80.5\n")
    accepted(capsys, ["correct", path, "--crs", "EPSG:32616", "--method", "raw", "--out", out])


# --------------------------------------------------------------------------- 6. antimeridian


def test_data_across_the_antimeridian_get_zone_60_or_1(tmp_path, capsys):
    n = 40
    lon = np.where(np.arange(n) % 2 == 0, 179.9999, -179.9999) + 0.0
    lat = -17.0 + 2e-6 * np.arange(n)
    path = tmp_path / "fiji.csv"
    pd.DataFrame({"Latitude": lat, "Longitude": lon, "EM61": np.ones(n)}).to_csv(path, index=False)
    out = tmp_path / "out.gpkg"
    accepted(capsys, ["correct", path, "--method", "raw", "--out", out])
    fixes = pyogrio.read_dataframe(out, layer="fixes")
    assert fixes.crs.to_epsg() in (32760, 32701)
    east = fixes["easting"].to_numpy()
    north = fixes["northing"].to_numpy()
    # sensible eastings: inside the zone's range, and the steps across the antimeridian are
    # the geodesic distances (about 21 m), not a jump across the globe
    assert ((east > 100e3) & (east < 900e3)).all()
    steps = np.hypot(np.diff(east), np.diff(north))
    _, _, geodesic = pyproj.Geod(ellps="WGS84").inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    np.testing.assert_allclose(steps, geodesic, rtol=2e-3)


@pytest.mark.parametrize(("west", "epsg"), [(179.8, 32660), (-179.99, 32601)])
def test_antimeridian_zone_follows_the_data_centre(west, epsg):
    from processing.crs import utm_crs_for

    lon = np.array([west, -179.9, -179.95])
    assert utm_crs_for(lon, np.array([10.0, 10.0, 10.0])).to_epsg() == epsg


def test_elevation_near_1e300_is_no_elevation(tmp_path, capsys):
    frame = lawnmower()
    frame["Elevation"] = 100.0 + 0.01 * np.arange(len(frame))
    blank = frame.copy()
    frame.loc[45, "Elevation"] = 1e300
    blank.loc[45, "Elevation"] = np.nan
    results = []
    for name, table in (("huge", frame), ("blank", blank)):
        path = tmp_path / f"{name}.csv"
        table.to_csv(path, index=False)
        out = tmp_path / f"{name}.gpkg"
        argv = ["correct", path, "--method", "smoother", "--antenna-height", "1.2", "--out", out]
        accepted(capsys, argv)
        results.append(pyogrio.read_dataframe(out, layer="fixes"))
    huge, reference = results
    assert huge.loc[45, "Elevation"] == 1e300  # carried as read
    # the dummy tilts nothing: the result is that of a blank elevation cell
    np.testing.assert_allclose(huge["easting"], reference["easting"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(huge["northing"], reference["northing"], rtol=0, atol=1e-9)


def _gga(second, lat_min, lon="08700.000,W"):
    body = f"GPGGA,1200{second:02d},3700.{lat_min:03d},N,{lon},1,09,0.9,75.0,M,-34.0,M,,"
    checksum = 0
    for char in body:
        checksum ^= ord(char)
    return f"${body}*{checksum:02X}"


def test_utm_zone_far_from_an_nmea_log(tmp_path, capsys):
    path = tmp_path / "track.nmea"
    path.write_text("\n".join(_gga(k, k) for k in range(10)) + "\n")
    out = tmp_path / "out.gpkg"
    refused(
        capsys,
        ["correct", path, "--crs", "EPSG:32633", "--out", out],
        "UTM zone 33N",
        "EPSG:32616",
        "column 'longitude'",
    )
    accepted(capsys, ["correct", path, "--crs", "EPSG:32616", "--method", "raw", "--out", out])


def test_utm_zone_far_from_a_geonics_log(tmp_path, capsys):
    # the real EM31 sea-ice survey lies at 64.4° W (zone 20N)
    source = REAL / "geonics_em31_sea_ice" / "041118A.R31"
    out = tmp_path / "out.gpkg"
    refused(capsys, ["correct", source, "--crs", "EPSG:32633", "--out", out], "EPSG:32620")
