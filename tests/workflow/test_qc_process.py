"""Field QC through ``cartgps process``: the settings file, the summary, the GeoPackage record."""

import subprocess
import sys

import pytest

from processing.io import read_geopackage
from processing.simulation import DEFAULT_TARGETS, realistic_survey

CARTGPS = [sys.executable, "-m", "processing.cli"]


def run(*args):
    return subprocess.run(
        [*CARTGPS, *map(str, args)],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "TQDM_DISABLE": "1"},
    )


@pytest.fixture
def survey_csv(tmp_path):
    sim = realistic_survey(seed=21, n_passes=4, pass_length=6.0, targets=DEFAULT_TARGETS[:2])
    path = tmp_path / "cart.csv"
    sim.data.to_csv(path, index=False)
    return path


@pytest.mark.slow
def test_process_reports_qc_and_records_it(survey_csv, tmp_path):
    settings = tmp_path / "qc.toml"
    settings.write_text("max_speed_m_s = 0.3  # the simulated cart drives 0.5 m/s\n")
    out = tmp_path / "out.gpkg"
    done = run("process", survey_csv, "--emi-channel", "EM61", "--qc-settings", settings,
               "--out", out)  # fmt: skip
    assert done.returncode == 0, done.stderr  # a QC fail is no error
    assert "QC: " in done.stdout
    assert "QC fail: speed median 0.5 m/s > 0.3 m/s" in done.stderr
    qc = read_geopackage(out).metadata["qc"]
    assert qc["settings"]["max_speed_m_s"] == 0.3
    figures = {f["check"]: f for f in qc["figures"]}
    assert figures["speed median"]["status"] == "fail"
    assert figures["speed median"]["value"] == pytest.approx(0.5, rel=0.05)
    assert figures["along-track spacing median"]["status"] == "pass"
    assert figures["noise EM61"]["unit"] == "mV"
    assert qc["passed"] is False


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("max_speed_m_s = 1.0\nmax_sped = 2\n", "unknown QC setting 'max_sped'"),
        ("max_sample_spacing_m = -0.25\n", "max_sample_spacing_m must be finite and > 0"),
        ("max_no_fix_share = 5\n", "max_no_fix_share must lie in [0.0, 1.0]"),
    ],
)
def test_a_bad_settings_file_is_status_2_and_writes_nothing(survey_csv, tmp_path, text, message):
    settings = tmp_path / "qc.toml"
    settings.write_text(text)
    out = tmp_path / "out.gpkg"
    done = run("process", survey_csv, "--emi-channel", "EM61", "--qc-settings", settings,
               "--out", out)  # fmt: skip
    assert done.returncode == 2
    assert message in done.stderr
    assert "qc.toml" in done.stderr and "Fix:" in done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()
    assert not list(tmp_path.glob("out*"))
