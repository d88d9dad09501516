"""Hostile options and degenerate surveys (issue 13, section 3): one clear message, or the result.

Each case runs the command in-process (``processing.cli.main``) and checks the outcome a
field user needs: exit status 2 with one message that names the file or option, the
rule and the fix, no traceback and nothing written; or the correct result. Checks that
can be made before the work are made before it: a spy on the correction proves it.
"""

import numpy as np
import pandas as pd
import papermill
import pyogrio
import pytest

import processing.positioning._correction
from processing import SurveyError, read_survey
from processing.anomalies import grid
from processing.cli import main
from processing.io import FIXES_COLUMNS
from processing.positioning import correct
from processing.workflow import process_survey


def cart_survey(path, *, lines=4, per_line=100, step=0.05, line_spacing=0.5, seed=3):
    """A small serpentine cart survey at UTM-sized coordinates, with noise channels."""
    rng = np.random.default_rng(seed)
    along = step * np.arange(per_line)
    east = np.concatenate([along if k % 2 == 0 else along[::-1] for k in range(lines)])
    north = np.repeat(line_spacing * np.arange(lines), per_line)
    n = east.size
    frame = pd.DataFrame(
        {
            "Easting": (500000.0 + east + rng.normal(0, 0.01, n)).round(4),
            "Northing": (4100000.0 + north + rng.normal(0, 0.01, n)).round(4),
            "Time": (1.7e9 + 0.1 * np.arange(n)).round(1),
            "Line": np.repeat(np.arange(lines) + 1, per_line),
            "EM61": rng.normal(10, 1, n).round(3),
            "MAG": rng.normal(50000, 1, n).round(2),
        }
    )
    frame.to_csv(path, index=False)
    return path


@pytest.fixture
def survey_csv(tmp_path):
    return cart_survey(tmp_path / "cart.csv")


@pytest.fixture
def no_correction(monkeypatch):
    """Fail the test if any position correction starts: the check must come first."""

    def refuse(*args, **kwargs):
        raise AssertionError("the correction ran before the options were checked")

    monkeypatch.setattr(processing.positioning._correction, "correct", refuse)


def refused(capsys, argv, out, *words):
    """Run the command; it must exit 2 with one message holding ``words``, writing nothing."""
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert status == 2, captured.err
    lines = [line for line in captured.err.splitlines() if line.strip()]
    assert len(lines) == 1, captured.err
    message = lines[0]
    assert "Traceback" not in captured.err
    assert "Fix:" in message and message.count("Fix:") == 1, message
    for word in words:
        assert str(word) in message, message
    folder = out.parent
    assert not out.exists()
    assert not [p for p in folder.iterdir() if p.suffix in (".gpkg", ".tif", ".qml")], list(
        folder.iterdir()
    )
    return message


# ---- crashes: a cart that never moved, or moved along one line only -------------------------


def still_or_straight(path, kind, n=400, seed=0):
    rng = np.random.default_rng(seed)
    if kind == "still":
        east, north = np.full(n, 500000.0), np.full(n, 4100000.0)
    elif kind == "straight":
        east, north = 500000.0 + 0.05 * np.arange(n), np.full(n, 4100000.0)
    elif kind == "one noisy pass":  # 2 cm of GPS noise about one line
        east = 500000.0 + 0.05 * np.arange(n) + rng.normal(0, 0.02, n)
        north = 4100000.0 + rng.normal(0, 0.02, n)
    elif kind == "noisy still":  # a cart standing, its fixes a few centimetres apart
        east, north = 500000.0 + rng.normal(0, 0.02, n), 4100000.0 + rng.normal(0, 0.02, n)
    else:  # one diagonal line, exactly collinear
        east, north = 500000.0 + 0.05 * np.arange(n), 4100000.0 + 0.05 * np.arange(n)
    pd.DataFrame(
        {"Easting": east, "Northing": north, "EM61": rng.normal(10, 1, n).round(3)}
    ).to_csv(path, index=False)
    return path


@pytest.mark.parametrize("kind", ["still", "straight", "diagonal", "one noisy pass", "noisy still"])
def test_process_on_a_cart_that_never_covered_an_area_says_so(tmp_path, capsys, kind):
    path = still_or_straight(tmp_path / f"{kind.replace(' ', '_')}.csv", kind)
    out = tmp_path / "out.gpkg"
    argv = ["process", path, "--crs", "EPSG:32616", "--emi-channel", "EM61", "--out", out]
    message = refused(capsys, argv, out, path.name, "a grid needs fixes spread over an area")
    assert "cartgps correct" in message  # the fix: positions alone need no grid


def test_process_survey_and_grid_raise_the_same_rule_on_collinear_fixes(tmp_path):
    survey = read_survey(still_or_straight(tmp_path / "line.csv", "straight"), crs="EPSG:32616")
    with pytest.raises(SurveyError, match="a grid needs fixes spread over an area"):
        process_survey(survey, emi_channel="EM61")
    e = 500000.0 + 0.05 * np.arange(50)
    for north in (np.full(50, 4100000.0), 4100000.0 + 2 * (e - e[0])):
        with pytest.raises(SurveyError, match="a grid needs fixes spread over an area"):
            grid(e, north, np.ones(50), spacing=0.1)


def test_a_single_point_is_a_point_not_a_qhull_error():
    with pytest.raises(SurveyError, match="one point"):
        grid(np.full(10, 3.0), np.full(10, 4.0), np.arange(10.0), spacing=0.1)


def test_correct_on_a_still_cart_still_writes_every_row(tmp_path, capsys):
    # positions need no area: correct keeps working and writes every row
    path = still_or_straight(tmp_path / "still.csv", "still", n=50)
    out = tmp_path / "still.gpkg"
    assert main(["correct", str(path), "--crs", "EPSG:32616", "--out", str(out)]) == 0
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert len(back) == 50
    np.testing.assert_allclose(back["easting"], 500000.0, atol=1e-6)


# ---- more columns than a GeoPackage layer holds ------------------------------------------------


def wide_survey(path, carried, n=30):
    columns = {
        "Easting": 500000.0 + 0.05 * np.arange(n),
        "Northing": 4100000.0 + 0.01 * np.sin(np.arange(n)),
    }
    columns.update({f"c{i}": np.arange(n) + float(i) for i in range(carried)})
    pd.DataFrame(columns).to_csv(path, index=False)
    return path


# the fixes layer holds its own columns, every carried input column, fid and geom
MOST_CARRIED = 2000 - len(FIXES_COLUMNS) - 2


def test_too_many_columns_are_refused_before_the_work(tmp_path, capsys, no_correction):
    path = wide_survey(tmp_path / "wide.csv", MOST_CARRIED + 1)
    out = tmp_path / "wide.gpkg"
    argv = ["correct", path, "--crs", "EPSG:32616", "--method", "raw", "--out", out]
    refused(capsys, argv, out, path.name, "2001 columns", "2000", "Fix:")
    argv = ["process", path, "--crs", "EPSG:32616", "--emi-channel", "c3", "--out", out]
    refused(capsys, argv, out, path.name, "2001 columns", "2000")


def test_the_widest_layer_a_geopackage_holds_is_written_whole(tmp_path, capsys):
    path = wide_survey(tmp_path / "wide.csv", MOST_CARRIED)
    out = tmp_path / "wide.gpkg"
    argv = ["correct", path, "--crs", "EPSG:32616", "--method", "raw", "--out", out]
    assert main([str(a) for a in argv]) == 0, capsys.readouterr().err
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert len(back.columns) == 2000 - 1  # the fid is the index, not a column
    np.testing.assert_array_equal(back[f"c{MOST_CARRIED - 1}"], np.arange(30) + MOST_CARRIED - 1)


# ---- filter order against the survey ------------------------------------------------------------


@pytest.mark.parametrize("method,order", [("lpf", 400), ("linear-predictive", 400)])
def test_order_beyond_the_fixes_is_refused(
    survey_csv, tmp_path, capsys, no_correction, method, order
):
    out = tmp_path / "o.gpkg"
    argv = ["correct", survey_csv, "--method", method, "--order", order, "--out", out]
    refused(capsys, argv, out, survey_csv.name, "--order 400", "400 fixes")


def test_order_with_a_method_that_ignores_it_is_refused(
    survey_csv, tmp_path, capsys, no_correction
):
    out = tmp_path / "o.gpkg"
    argv = ["correct", survey_csv, "--method", "smoother", "--order", 4, "--out", out]
    refused(capsys, argv, out, "--order", "lpf", "linear-predictive")


def test_largest_order_the_fixes_allow_is_the_filter_over_all_of_them(tmp_path, capsys):
    # 21 fixes on a line: order 20 is one window over every fix, order 22 one too many
    path = tmp_path / "short.csv"
    e = 500000.0 + 0.05 * np.arange(21) + np.random.default_rng(1).normal(0, 0.01, 21)
    pd.DataFrame({"Easting": e, "Northing": 4100000.0 + 0.0 * e}).to_csv(path, index=False)
    out = tmp_path / "short.gpkg"
    argv = ["correct", path, "--crs", "EPSG:32616", "--method", "lpf", "--order", "20"]
    assert main([*map(str, argv), "--out", str(out)]) == 0, capsys.readouterr().err
    back = pyogrio.read_dataframe(out, layer="fixes")
    assert back["easting"].iloc[10] == pytest.approx(e.mean(), abs=1e-6)
    (tmp_path / "again").mkdir()
    out2 = tmp_path / "again" / "short.gpkg"
    refused(capsys, [*argv[:-1], "22", "--out", out2], out2, "--order 22", "21 fixes")


def test_library_correct_gives_the_commands_message(tmp_path):
    survey = read_survey(cart_survey(tmp_path / "c.csv"), crs="EPSG:32616")
    with pytest.raises(SurveyError, match="order 400.*400 fixes"):
        correct(survey, "lpf", order=400)
    with pytest.raises(SurveyError, match="antenna_height.* 5 m"):
        correct(survey, "smoother", antenna_height=1e6)


# ---- absurd lengths and angles -------------------------------------------------------------------


ABSURD = {
    "antenna height huge": (["--antenna-height", "1e6"], "--antenna-height"),
    "antenna height negative": (["--antenna-height", "-1"], "--antenna-height"),
    "antenna height nan": (["--antenna-height", "nan"], "--antenna-height"),
    "antenna offset huge": (["--antenna-height", "1.2", "--antenna-offset", "0,0,100"], "offset"),
    "antenna offset alone": (["--antenna-offset", "0.1,0,0"], "--antenna-height"),
    "emi height huge": (["--emi-height", "1e6"], "--emi-height"),
    "mag height negative": (["--mag-height", "-0.3"], "--mag-height"),
    "spacing tiny": (["--spacing", "1e-6"], "--spacing"),
    "spacing beyond the survey": (["--spacing", "1000"], "--spacing"),
    "inclination": (["--field-inclination", "95", "--field-declination", "2"], "inclination"),
    "declination": (["--field-inclination", "65", "--field-declination", "200"], "declination"),
}


@pytest.mark.parametrize("name", sorted(ABSURD))
def test_absurd_values_are_refused_before_the_work(
    survey_csv, tmp_path, capsys, no_correction, name
):
    extra, word = ABSURD[name]
    out = tmp_path / "p.gpkg"
    argv = ["process", survey_csv, "--emi-channel", "EM61", "--mag-channel", "MAG"]
    if "inclination" not in name and "declination" not in name:
        extra = [*extra, "--field-inclination", "65", "--field-declination", "2"]
    refused(capsys, [*argv, *extra, "--out", out], out, word)


def test_correct_refuses_an_absurd_mast(survey_csv, tmp_path, capsys, no_correction):
    out = tmp_path / "c.gpkg"
    argv = ["correct", survey_csv, "--antenna-height", "1e6", "--out", out]
    refused(capsys, argv, out, "--antenna-height", "5 m")


def test_report_checks_its_options_before_starting_a_kernel(
    survey_csv, tmp_path, capsys, monkeypatch
):
    def no_kernel(*args, **kwargs):
        raise AssertionError("the report notebook started before the options were checked")

    monkeypatch.setattr(papermill, "execute_notebook", no_kernel)
    out = tmp_path / "report"
    for extra, word in (
        (["--antenna-height", "100"], "--antenna-height"),
        (["--emi-channel", "Easting"], "easting"),
        (["--emi-channel", "EM61", "--mag-channel", "EM61"], "both"),
    ):
        status = main(["report", str(survey_csv), "--out", str(out), *extra])
        err = capsys.readouterr().err
        assert status == 2 and word in err and "Fix:" in err and "Traceback" not in err, err
        assert not out.exists()


# ---- channels that are not channels --------------------------------------------------------------


@pytest.mark.parametrize(
    "option,column,role",
    [
        ("--emi-channel", "Easting", "easting"),
        ("--emi-channel", "Northing", "northing"),
        ("--mag-channel", "Time", "time"),
        ("--emi-channel", "Line", "line"),
    ],
)
def test_a_role_column_given_as_a_channel_is_refused(
    survey_csv, tmp_path, capsys, no_correction, option, column, role
):
    out = tmp_path / "p.gpkg"
    argv = ["process", survey_csv, option, column, "--out", out]
    argv += ["--field-inclination", "65", "--field-declination", "2"]
    message = refused(capsys, argv, out, survey_csv.name, f"'{column}'", role)
    assert "EM61" in message and "MAG" in message  # the channels there are


def test_one_column_as_both_channels_is_refused(survey_csv, tmp_path, capsys, no_correction):
    out = tmp_path / "p.gpkg"
    argv = ["process", survey_csv, "--emi-channel", "EM61", "--mag-channel", "EM61"]
    argv += ["--field-inclination", "65", "--field-declination", "2", "--out", out]
    refused(capsys, argv, out, survey_csv.name, "'EM61'", "both")


def test_a_missing_channel_is_found_before_the_work(survey_csv, tmp_path, capsys, no_correction):
    out = tmp_path / "p.gpkg"
    argv = ["process", survey_csv, "--emi-channel", "EM99", "--out", out]
    refused(capsys, argv, out, survey_csv.name, "EM99", "EM61")


def test_process_survey_gives_the_commands_message(tmp_path):
    survey = read_survey(cart_survey(tmp_path / "c.csv"), crs="EPSG:32616")
    with pytest.raises(SurveyError, match="'Easting'.*easting"):
        process_survey(survey, emi_channel="Easting")
    with pytest.raises(SurveyError, match="both"):
        process_survey(
            survey,
            emi_channel="EM61",
            mag_channel="EM61",
            field_inclination=65,
            field_declination=2,
        )
    with pytest.raises(SurveyError, match="inclination"):
        process_survey(survey, mag_channel="MAG", field_inclination=95, field_declination=2)


# ---- outputs the writer would refuse, found before the work ------------------------------------


def test_an_output_that_is_not_a_geopackage_is_refused_first(
    survey_csv, tmp_path, capsys, no_correction
):
    out = tmp_path / "result.csv"
    refused(capsys, ["correct", survey_csv, "--out", out], out, "result.csv", "GeoPackage")
    argv = ["process", survey_csv, "--emi-channel", "EM61", "--out", out]
    refused(capsys, argv, out, "result.csv", "GeoPackage")


def test_an_existing_grid_geotiff_is_found_before_the_work(
    survey_csv, tmp_path, capsys, no_correction
):
    (tmp_path / "done").mkdir()
    out = tmp_path / "done" / "p.gpkg"
    tif = tmp_path / "done" / "p_grid_em61.tif"
    tif.write_bytes(b"an earlier run's grid")
    argv = ["process", survey_csv, "--emi-channel", "EM61", "--out", out]
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 2 and "p_grid_em61.tif" in err and "--overwrite" in err, err
    assert "Traceback" not in err and not out.exists()
    assert tif.read_bytes() == b"an earlier run's grid"


def test_a_campaign_refuses_a_too_wide_survey_and_processes_the_others(tmp_path, capsys):
    folder = tmp_path / "surveys"
    folder.mkdir()
    wide_survey(folder / "wide.csv", MOST_CARRIED + 1)
    wide_survey(folder / "narrow.csv", 3)
    out = tmp_path / "campaign"
    status = main(
        ["process", str(folder), "--crs", "EPSG:32616", "--method", "raw", "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err, err
    assert "wide.csv" in err and "2001 columns" in err and "Fix:" in err, err
    assert (out / "narrow.gpkg").exists() and not (out / "wide.gpkg").exists()


def test_imu_without_the_mast_height_is_refused_before_reading(tmp_path, capsys):
    # the option alone decides it: not even a missing survey is looked at first
    out = tmp_path / "i.gpkg"
    argv = ["correct", tmp_path / "not_read.csv", "--method", "imu", "--out", out]
    refused(capsys, argv, out, "imu", "--antenna-height")


def test_two_channels_that_would_share_one_grid_layer_are_refused(tmp_path, capsys, no_correction):
    path = cart_survey(tmp_path / "twin.csv")
    frame = pd.read_csv(path)
    frame["EM_61"] = frame["EM61"]
    frame["EM 61"] = frame["EM61"] + 1.0  # another column, but one raster table name
    frame.to_csv(path, index=False)
    out = tmp_path / "t.gpkg"
    argv = ["process", path, "--emi-channel", "EM_61", "--mag-channel", "EM 61"]
    argv += ["--field-inclination", "65", "--field-declination", "2", "--out", out]
    refused(capsys, argv, out, "grid_em_61", "'EM_61'", "'EM 61'")


@pytest.mark.parametrize("azimuth", [0.0, 30.0, 90.0, 135.0])
def test_grid_area_width_is_the_strips_whatever_its_direction(azimuth):
    # a uniform strip w wide is 4 sd = 4 w / sqrt(12) = 1.15 w wide: 0.05 m is no area at
    # 0.1 m cells, 0.2 m is; the direction and the UTM-sized origin must not matter
    from processing._validation import check_grid_area

    rng = np.random.default_rng(5)
    along, a = rng.uniform(0, 50, 5000), np.radians(azimuth)
    for width, ok in ((0.05, False), (0.2, True)):
        across = rng.uniform(0, width, along.size)
        east = 500000.0 + along * np.sin(a) + across * np.cos(a)
        north = 4100000.0 + along * np.cos(a) - across * np.sin(a)
        if ok:
            check_grid_area(east, north, 0.1)
        else:
            with pytest.raises(SurveyError, match="by about 0.058 m"):
                check_grid_area(east, north, 0.1)
