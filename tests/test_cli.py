"""The ``cartgps`` command as a user runs it: a real subprocess, real files."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyogrio
import pytest
from _helpers import REAL, brute_linear_predictive, brute_lowpass

CARTGPS = [sys.executable, "-m", "processing.cli"]


def run(*args, cwd=None):
    return subprocess.run([*CARTGPS, *map(str, args)], capture_output=True, text=True, cwd=cwd)


def write(path, text, encoding="utf-8"):
    path.write_text(text, encoding=encoding)
    return path


@pytest.fixture
def mixed_csv(tmp_path):
    """A mixed-type CSV: floats, ints, text, blanks, timestamps, and rows without a fix."""
    rng = np.random.default_rng(11)
    n = 60
    east = 500000 + 0.05 * np.arange(n) + rng.normal(scale=0.01, size=n)
    north = 4100000 + rng.normal(scale=0.01, size=n)
    frame = pd.DataFrame(
        {
            "Easting": east.round(4),
            "Northing": north.round(4),
            "Time": pd.date_range("2024-05-01T10:00:00", periods=n, freq="100ms", tz="UTC"),
            "EM61_ch1": rng.normal(10, 2, n).round(3),
            "Station": np.arange(n) + 100,
            "Operator": ["ann", "bob", "cy"] * (n // 3),
            "Note": [""] * n,
        }
    )
    frame.loc[7, "Note"] = "wet ground"
    frame.loc[[12, 30], ["Easting", "Northing"]] = np.nan  # rows without a fix
    path = tmp_path / "mixed.csv"
    frame.to_csv(path, index=False, date_format="%Y-%m-%dT%H:%M:%S.%fZ")
    return path, frame


def test_every_row_and_column_reaches_fixes_unchanged(mixed_csv, tmp_path):
    path, frame = mixed_csv
    before = path.read_bytes()
    out = tmp_path / "out.gpkg"
    result = run("correct", path, "--method", "lpf", "--out", out)
    assert result.returncode == 0, result.stderr
    assert path.read_bytes() == before  # the input is never written to
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert len(back) == len(frame)
    np.testing.assert_array_equal(back["fix_id"], np.arange(len(frame)))
    np.testing.assert_allclose(back["easting_raw"], frame["Easting"], equal_nan=True)
    np.testing.assert_allclose(back["northing_raw"], frame["Northing"], equal_nan=True)
    assert back["has_fix"].tolist() == frame["Easting"].notna().tolist()
    assert back.loc[[12, 30], "easting"].isna().all()
    np.testing.assert_allclose(back["EM61_ch1"], frame["EM61_ch1"])
    assert back["Station"].tolist() == frame["Station"].tolist()
    assert back["Operator"].tolist() == frame["Operator"].tolist()
    assert back.loc[7, "Note"] == "wet ground"
    # timestamps arrive as datetimes (GeoPackage keeps milliseconds)
    times = pd.to_datetime(back["Time"], utc=True)
    assert (times == frame["Time"]).all()


@pytest.mark.parametrize("order", [2, 6, 12])
def test_lpf_and_linear_predictive_equal_the_reports_algorithms(mixed_csv, tmp_path, order):
    path, frame = mixed_csv
    ok = frame["Easting"].notna().to_numpy()
    for method, reference in (
        ("lpf", lambda v: brute_lowpass(v, order, "rectangular")),
        ("linear-predictive", lambda v: brute_linear_predictive(v, order)),
    ):
        out = tmp_path / f"{method}-{order}.gpkg"
        args = ["correct", path, "--method", method, "--order", order, "--out", out]
        if method == "lpf":
            args += ["--window", "rectangular"]
        result = run(*args)
        assert result.returncode == 0, result.stderr
        back = pyogrio.read_dataframe(out, layer="fixes")
        for axis in ("Easting", "Northing"):
            expected = reference(frame[axis].to_numpy()[ok])  # over the fixes, in order
            got = back[axis.lower()].to_numpy()[ok]
            assert np.max(np.abs(got - expected)) < 1e-6  # far below the 1 mm asked for


BAD_INPUTS = {
    "empty.csv": ("", "empty"),
    "header_only.csv": ("Easting,Northing,EM61\n", "but no data rows"),
    "no_coordinates.csv": ("a,b\n1,2\n3,4\n", "no coordinate columns"),
    "text_in_coordinate.csv": ("E,N\n1,2\n3,oops\n5,6\n", "line 3"),
    "duplicate_columns.csv": ("E,N,EM,em\n1,2,3,4\n5,6,7,8\n", "duplicate"),
    "infinite.csv": ("E,N\n1,2\ninf,4\n5,6\n", "infinite"),
    "latitude_out_of_range.csv": ("Lat,Lon\n45,-87\n95,-87\n46,-87\n", "latitude"),
    "one_fix.csv": ("E,N\n1,2\n,\n", "at least two"),
    "garbage.csv": (None, "binary"),
}


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_input_gives_status_2_one_message_and_no_output(tmp_path, name):
    text, expected = BAD_INPUTS[name]
    path = tmp_path / name
    if text is None:
        path.write_bytes(bytes(range(256)) * 8)
    else:
        write(path, text)
    out = tmp_path / "out.gpkg"
    result = run("correct", path, "--out", out)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert name in lines[0] and expected.lower() in lines[0].lower(), lines[0]
    assert "Fix:" in lines[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [path]  # no partial output either


@pytest.mark.parametrize(
    "name, text, encoding",
    [
        ("bom.csv", "\ufeffEasting,Northing,EM\n1.0,2.0,3\n1.05,2.0,4\n1.1,2.0,5\n", "utf-8"),
        ("semicolon.csv", "X;Y;EM\n1,0;2,0;3\n1,05;2,0;4\n1,1;2,0;5\n", "utf-8"),
        ("gaps.csv", "Easting,Northing,EM\n1.0,2.0,3\n,,4\n1.1,2.0,5\n1.15,2.0,6\n", "utf-8"),
        ("zero_zero.csv", "Lat,Lon,EM\n45.0,-87.0,1\n0,0,2\n45.00001,-87.0,3\n", "utf-8"),
    ],
)
def test_awkward_but_valid_inputs_succeed(tmp_path, name, text, encoding):
    path = write(tmp_path / name, text, encoding)
    out = tmp_path / "out.gpkg"
    result = run("correct", path, "--out", out)
    assert result.returncode == 0, result.stderr
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert len(back) == 3 if name != "gaps.csv" else len(back) == 4
    if name in ("gaps.csv", "zero_zero.csv"):
        assert (~back["has_fix"]).sum() == 1


def test_refuses_to_write_over_input_or_existing_output(tmp_path, mixed_csv):
    path, _ = mixed_csv
    copy = tmp_path / "copy.gpkg"
    shutil.copy(path, copy)  # a CSV under a .gpkg name: the input path itself as output
    before = copy.read_bytes()
    result = run("correct", copy, "--out", copy, "--overwrite")
    assert result.returncode == 2 and "never writes over its input" in result.stderr
    assert copy.read_bytes() == before
    out = tmp_path / "out.gpkg"
    assert run("correct", path, "--out", out).returncode == 0
    stamp = out.stat().st_mtime_ns
    again = run("correct", path, "--out", out)
    assert again.returncode == 2 and "--overwrite" in again.stderr
    assert out.stat().st_mtime_ns == stamp
    assert run("correct", path, "--out", out, "--overwrite").returncode == 0


def test_real_em31_logger_file_through_the_command(tmp_path):
    src = REAL / "geonics_em31_sea_ice" / "041118A.R31"
    out = tmp_path / "em31.gpkg"
    result = run("correct", src, "--method", "lpf", "--out", out)
    assert result.returncode == 0, result.stderr
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert len(back) == 2703  # every reading
    assert back.crs.to_epsg() == 32620  # UTM zone 20N at 64.4° W
    assert {"conductivity", "inphase", "latitude", "longitude"} <= set(back.columns)


def test_unknown_option_value_is_status_2(tmp_path, mixed_csv):
    path, _ = mixed_csv
    result = run("correct", path, "--method", "magic", "--out", tmp_path / "o.gpkg")
    assert result.returncode == 2 and "invalid choice" in result.stderr


def test_console_script_is_installed():
    exe = Path(sys.executable).with_name("cartgps")
    result = subprocess.run([exe, "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "correct" in result.stdout


def test_report_and_process_refuse_bad_input_cleanly(tmp_path, mixed_csv):
    path, _ = mixed_csv
    missing = run("report", tmp_path / "nope.csv", "--out", tmp_path / "rep")
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    assert "nope.csv" in missing.stderr
    nochan = run("process", path, "--emi-channel", "EM99", "--out", tmp_path / "p.gpkg")
    assert nochan.returncode == 2 and "EM99" in nochan.stderr and "Traceback" not in nochan.stderr
    assert "EM61_ch1" in nochan.stderr  # the message lists the channels there are
    assert not (tmp_path / "p.gpkg").exists()
