"""More hostile inputs to the readers (issue 13, section 3, "Nothing lost" and "Reading").

Text cells that pandas would take for missing values (``NA``, ``null``, ``N/A``, ``nan``), codes
with leading zeros in Geosoft XYZ, Geosoft XYZ without ``Line`` blocks, a pipe given to
``cartgps process``, and delimited files with a few lines of NUL bytes. Each outcome is either
every row and value intact, or one ``SurveyError`` naming the file and line.
"""

import hashlib
import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyogrio
import pytest
from _helpers import REAL, ROOT

from processing import correct, write_geopackage
from processing.errors import FormatError
from processing.io import read_geopackage, read_survey

REPO = ROOT
CARTGPS_EXE = Path(sys.executable).parent / "cartgps"
EXAMPLE = REPO / "example_surveys" / "realistic_survey.csv"
R31 = REAL / "geonics_em31_sea_ice" / "041118A.R31"


def fixes_layer(tmp_path, survey, name="out.gpkg"):
    out = write_geopackage(tmp_path / name, survey, correct(survey, "raw"))
    return pyogrio.read_dataframe(out, layer="fixes")


# --------------------------------------------------------------------------- text like missing


def test_text_cells_that_look_missing_stay_text_in_delimited_files(tmp_path):
    path = tmp_path / "targets.csv"
    path.write_text(
        "E,N,Target_ID,Notes,EM61\n"
        "0,0,NA,null,1.5\n"
        "1,0,N/A,nan,NA\n"
        "2,0,T3,-,\n"
        "3,0,T4,,nan\n"
        "4,0,None,NULL,4.25\n"
    )
    survey = read_survey(path)
    layer = fixes_layer(tmp_path, survey)
    assert layer["Target_ID"].tolist() == ["NA", "N/A", "T3", "T4", "None"]
    # only the genuinely empty cell is missing in a text column
    assert layer["Notes"].tolist()[:3] == ["null", "nan", "-"]
    assert pd.isna(layer["Notes"][3]) and layer["Notes"][4] == "NULL"
    # a numeric channel: blank, NA and nan are no reading
    assert pd.api.types.is_float_dtype(layer["EM61"])
    np.testing.assert_array_equal(layer["EM61"], [1.5, np.nan, np.nan, np.nan, 4.25])


def test_missing_markers_in_coordinates_and_time_are_no_value(tmp_path):
    path = tmp_path / "gaps.csv"
    path.write_text(
        "E,N,Time,Code\n"
        "0,0,2024-05-01T10:00:00Z,NA\n"
        "NA,NA,NA,x\n"
        "2,0,2024-05-01T10:00:02Z,y\n"
        "3,nan,2024-05-01T10:00:03Z,z\n"
    )
    survey = read_survey(path)
    assert survey.has_fix.tolist() == [True, False, True, False]
    assert np.isnan(survey.fixes["time"][1])
    assert np.diff(survey.fixes["time"].to_numpy()[[0, 2, 3]]).tolist() == [2.0, 1.0]
    assert survey.table["Code"].tolist() == ["NA", "x", "y", "z"]


def test_markers_among_codes_or_alone_stay_text_and_numbers_read_with_decimal_commas(tmp_path):
    path = tmp_path / "codes.csv"
    path.write_text(
        "E;N;Alt;Code;Target;EM61\n0,5;0;NA;007;N/A;1,25\n1,5;0;NA;NA;N/A;NA\n2,5;0;nan;010;;3,5\n"
    )
    survey = read_survey(path)
    np.testing.assert_array_equal(survey.easting, [0.5, 1.5, 2.5])
    assert np.isnan(survey.fixes["elevation"]).all()  # an altitude of NA only is no altitude
    layer = fixes_layer(tmp_path, survey)
    assert layer["Code"].tolist() == ["007", "NA", "010"]  # codes: text, the marker too
    assert layer["Target"].tolist()[:2] == ["N/A", "N/A"] and pd.isna(layer["Target"][2])
    np.testing.assert_array_equal(layer["EM61"], [1.25, np.nan, 3.5])


def test_text_cells_that_look_missing_stay_text_in_geosoft_xyz(tmp_path):
    path = tmp_path / "targets.xyz"
    path.write_text(
        "/ X Y EM61 Target_ID Notes\n"
        "Line 10\n"
        "0 0 1.5 NA null\n"
        "1 0 NA N/A nan\n"
        "2 0 2.5 T3 -\n"
        "3 0 * T4 None\n"
    )
    survey = read_survey(path)
    layer = fixes_layer(tmp_path, survey)
    assert layer["Target_ID"].tolist() == ["NA", "N/A", "T3", "T4"]
    assert layer["Notes"].tolist() == ["null", "nan", "-", "None"]
    np.testing.assert_array_equal(layer["EM61"], [1.5, np.nan, 2.5, np.nan])


def test_leading_zeros_stay_text_in_geosoft_xyz(tmp_path):
    path = tmp_path / "codes.xyz"
    path.write_text("/ X Y Code Station EM61\nLine 1\n0 0 007 1 1.5\n1 0 010 2 2.5\n2 0 100 3 3\n")
    survey = read_survey(path)
    layer = fixes_layer(tmp_path, survey)
    assert layer["Code"].tolist() == ["007", "010", "100"]
    assert layer["Station"].tolist() == [1, 2, 3]  # whole numbers without zeros stay numbers
    np.testing.assert_array_equal(layer["EM61"], [1.5, 2.5, 3.0])


# --------------------------------------------------------------------------- Geosoft without lines


def test_geosoft_xyz_without_line_blocks_is_one_unnamed_line(tmp_path):
    xyz = tmp_path / "nolines.xyz"
    xyz.write_text("/ X Y EM61\n0 0 1.5\n1 0 2.5\n2 0 3.5\n3 0 4.5\n")
    csv = tmp_path / "nolines.csv"
    csv.write_text("X,Y,EM61\n0,0,1.5\n1,0,2.5\n2,0,3.5\n3,0,4.5\n")
    layers = {}
    for path in (xyz, csv):  # as a delimited file without a line column reads
        out = write_geopackage(tmp_path / f"{path.suffix[1:]}.gpkg", *_read_raw(path))
        layers[path.suffix] = pyogrio.read_dataframe(out, layer="track_raw")
    for track in layers.values():
        assert track["line"].tolist() == [""]
        assert track["n_fixes"].tolist() == [4]
        np.testing.assert_allclose(track["length_m"], [3.0])


def _read_raw(path):
    survey = read_survey(path)
    return survey, correct(survey, "raw")


# --------------------------------------------------------------------------- a pipe to process


def test_process_reads_a_pipe_as_one_survey(tmp_path):
    lines = EXAMPLE.read_text().splitlines(keepends=True)
    data = "".join(lines[:301]).encode()  # header and 300 fixes: fast, still a survey
    out = tmp_path / "x.gpkg"
    result = subprocess.run(
        [str(CARTGPS_EXE), "process", "/dev/stdin", "--emi-channel", "EM61", "--out", str(out)],
        input=data,
        capture_output=True,
        env={**os.environ, "TQDM_DISABLE": "1"},
    )
    assert result.returncode == 0, result.stderr.decode()
    assert "Traceback" not in result.stderr.decode()
    layer = pyogrio.read_dataframe(out, layer="fixes")
    assert len(layer) == 300
    reference = pd.read_csv(io.BytesIO(data))
    np.testing.assert_allclose(layer["EM61"], reference["EM61"])
    contents = read_geopackage(out)
    assert contents.metadata["input_sha256"] == hashlib.sha256(data).hexdigest()
    assert contents.metadata["parameters"]["command"] == "process"


# --------------------------------------------------------------------------- NUL lines


def test_nul_lines_in_a_delimited_file_are_flagged_rows(tmp_path):
    path = tmp_path / "logger.csv"
    path.write_bytes(
        b"E,N,EM61,Note\n0,0,1.5,a\n1,0,2.5,b\n"
        + b"\x00" * 512  # a block the logger never wrote, glued to the next record
        + b"\n2,0,3.5,c\n\x00\x00\x00\x00\n4,0,5.5,e\n"
    )
    survey = read_survey(path)
    assert len(survey) == 6  # every line a row, in file order
    assert survey.has_fix.tolist() == [True, True, False, True, False, True]
    assert survey.table["fix_problem"].tolist() == ["", "", "NUL bytes", "", "NUL bytes", ""]
    np.testing.assert_array_equal(survey.table["EM61"], [1.5, 2.5, np.nan, 3.5, np.nan, 5.5])
    layer = fixes_layer(tmp_path, survey)
    assert layer["fix_problem"].tolist() == ["", "", "NUL bytes", "", "NUL bytes", ""]
    assert layer["Note"][[0, 1, 3, 5]].tolist() == ["a", "b", "c", "e"]
    assert layer["Note"][[2, 4]].isna().all()


def test_nul_line_beyond_the_sniffed_head_is_a_flagged_row(tmp_path):
    rows = "".join(f"{i},0,{i * 0.5}\n" for i in range(8000))  # ~100 kB before the damage
    path = tmp_path / "late.csv"
    path.write_bytes(b"E,N,EM61\n" + rows.encode() + b"\x00" * 30 + b"\n8000,0,4000\n")
    survey = read_survey(path)
    assert len(survey) == 8002
    assert survey.table["fix_problem"].tolist()[-3:] == ["", "NUL bytes", ""]
    assert survey.n_fixes == 8001


def test_a_nul_header_or_whitespace_layout_names_the_line(tmp_path):
    path = tmp_path / "header.csv"
    path.write_bytes(b"\x00\x00\x00\nE,N\n0,0\n1,0\n")
    with pytest.raises(FormatError, match=r"header\.csv: line 1: .*NUL bytes.*header"):
        read_survey(path)
    path = tmp_path / "spaces.txt"
    path.write_bytes(b"E N EM61\n0 0 1\n1 0 2\n\x00\x00\x00\n3 0 4\n4 0 5\n")
    with pytest.raises(FormatError, match=r"spaces\.txt: line 4: .*NUL bytes"):
        read_survey(path)


def test_binary_files_are_still_refused_and_logger_dumps_still_read(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(2, 2))
    axes.plot([0, 1], [0, 1])
    png = tmp_path / "picture.csv"
    figure.savefig(png, format="png")
    plt.close(figure)
    assert png.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(FormatError, match=r"binary"):
        read_survey(png)
    assert read_survey(R31).format == "geonics-r31"


# --------------------------------------------------------------------------- rows of other widths


def example_rows(n=40):
    return pd.read_csv(EXAMPLE, nrows=n)


def test_a_row_cut_short_is_read_with_blanks_not_as_one_column(tmp_path):
    # One row of 40 holds only its first three fields (a logger cut off mid-line): the
    # separator is still the comma, the row keeps its position, its missing cells are blank.
    lines = EXAMPLE.read_text().splitlines()[:41]
    lines[12] = ",".join(lines[12].split(",")[:3])
    path = tmp_path / "short.csv"
    path.write_text("\n".join(lines) + "\n")
    survey = read_survey(path)
    assert len(survey) == 40 and survey.roles["easting"] == "easting"
    expected = example_rows()
    row = survey.table.iloc[11]
    assert row["easting"] == expected["easting"][11]
    assert np.isnan(row["EM61"]) and np.isnan(row["roll"])
    np.testing.assert_array_equal(
        survey.table["EM61"].drop(index=11), expected["EM61"].drop(index=11)
    )


def test_semicolons_and_decimal_commas_beside_a_time_stamp(tmp_path):
    # A European export: ';' between fields, ',' in numbers, and an ISO time whose
    # fraction of a second has a point, which is not a number written with a point.
    expected = example_rows()
    path = tmp_path / "semicolon.csv"
    expected.to_csv(path, sep=";", decimal=",", index=False)
    survey = read_survey(path)
    np.testing.assert_array_equal(survey.easting, expected["easting"].to_numpy())
    np.testing.assert_array_equal(survey.table["EM61"], expected["EM61"])


def test_a_row_run_long_is_one_message_on_one_line(tmp_path):
    lines = EXAMPLE.read_text().splitlines()[:41]
    lines[10] += ",1,2,3"
    path = tmp_path / "long.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"line 11, saw 13") as caught:
        read_survey(path)
    assert "\n" not in str(caught.value)
