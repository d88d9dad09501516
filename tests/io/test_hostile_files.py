"""Hostile surroundings of the ``cartgps`` command: the files and folders it writes, signals.

Issue 13, section 3: a read-only output folder, a full disk, Ctrl-C, two runs racing for one
output, partial files of killed runs, ``.aux.xml`` sidecars, and error messages glued to the
progress bar. Every case runs the real console script in a subprocess on real files; the
read-only folder and the full disk are real tmpfs mounts (CI runs as root, and a ``chmod``
does not stop root), so these tests fail rather than skip when run as root without them.
"""

import os
import re
import select
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyogrio
import pytest
from _helpers import ROOT

CARTGPS = str(Path(sys.executable).with_name("cartgps"))
EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
QUIET = {**os.environ, "TQDM_DISABLE": "1"}
TQDM_LINE = re.compile(r"^[\w ]+:\s+\d+%\|")


def run(*args, env=QUIET, cwd=None):
    return subprocess.run(
        [CARTGPS, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd
    )


def one_clean_message(result, *expected):
    """Status 2, a single stderr line without traceback, holding every expected piece."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    # the campaign's progress bar ignores TQDM_DISABLE; its lines are not messages
    lines = [ln for ln in result.stderr.strip().splitlines() if not TQDM_LINE.match(ln)]
    assert len(lines) == 1, result.stderr
    for piece in expected:
        assert piece.lower() in lines[0].lower(), (piece, lines[0])
    assert "Fix:" in lines[0], lines[0]
    return lines[0]


def tmpfs(path, options):
    """Mount a tmpfs at ``path``: as root (CI) this must work; a developer's non-root run skips."""
    path.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        if os.geteuid() != 0 and not os.environ.get("CI"):
            pytest.skip("mounting a tmpfs needs root")
        pytest.fail(f"cannot mount a tmpfs as root: {done.stderr}")
    return path


@pytest.fixture
def mounts(tmp_path):
    made = []

    def mount(name, options):
        made.append(tmpfs(tmp_path / name, options))
        return made[-1]

    yield mount
    for path in made:
        subprocess.run(["umount", "-l", str(path)], check=True)


@pytest.fixture
def survey(tmp_path):
    """The example survey (1,417 fixes) in its own folder."""
    folder = tmp_path / "in"
    folder.mkdir()
    path = folder / "survey.csv"
    path.write_bytes(EXAMPLE.read_bytes())
    return path


# --- a read-only output folder, a full disk, a folder given as the output -----------------

WRITES = {
    "correct": lambda src, out: ("correct", src, "--out", out / "o.gpkg"),
    "process": lambda src, out: ("process", src, "--emi-channel", "EM61", "--out", out / "o.gpkg"),
    "campaign": lambda src, out: ("process", src.parent, "--out", out / "campaign"),
    "simulate": lambda src, out: ("simulate", "realistic", "--out", out / "o.csv"),
    # three CSVs of about 0.9 MB in all, more than the 64 KiB disk holds
    "study": lambda src, out: (
        "study",
        "gps-filters",
        "--realizations",
        "2",
        "--out",
        out / "s.csv",
    ),
}


@pytest.mark.parametrize("command", sorted(WRITES))
def test_read_only_output_folder_is_one_message_before_the_work(mounts, survey, command):
    folder = mounts("readonly", "size=1m")
    (folder / "campaign").mkdir()  # a campaign folder made before the disk turned read-only
    subprocess.run(["mount", "-o", "remount,ro", str(folder)], check=True)
    result = run(*WRITES[command](survey, folder))
    line = one_clean_message(result, str(folder), "read-only")
    assert "partial" not in line
    if command == "process":
        # before the work, not after it: with the progress bar on, it never started
        shown_env = {k: v for k, v in QUIET.items() if k != "TQDM_DISABLE"}
        shown = run(*WRITES[command](survey, folder), env=shown_env)
        assert shown.returncode == 2
        assert not re.search(r"^cartgps:\s+\d+%", shown.stderr, re.M), shown.stderr
    assert list(survey.parent.iterdir()) == [survey]


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(WRITES))
def test_full_disk_is_one_message_and_nothing_is_left(mounts, survey, command):
    folder = mounts("full", "size=64k")
    result = run(*WRITES[command](survey, folder))
    line = one_clean_message(result, "full")
    assert "partial" not in line
    assert str(folder) in line
    leftovers = [p for p in folder.rglob("*") if p.is_file()]
    assert leftovers == [], leftovers
    assert list(survey.parent.iterdir()) == [survey]


@pytest.mark.parametrize("command", ["correct", "simulate"])
def test_a_folder_as_output_is_named_as_given(tmp_path, survey, command):
    target = tmp_path / ("taken.gpkg" if command == "correct" else "taken.csv")
    target.mkdir()
    if command == "correct":
        args = ("correct", survey, "--out", target, "--overwrite")
    else:
        args = ("simulate", "line", "--out", target, "--overwrite")
    line = one_clean_message(run(*args), str(target), "folder")
    assert ".partial" not in line
    assert list(target.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", target.name]


# --- the progress bar and Ctrl-C ---------------------------------------------------------


def test_error_after_the_progress_bar_starts_on_its_own_line(mounts, survey):
    folder = mounts("full", "size=64k")
    env = {k: v for k, v in os.environ.items() if k != "TQDM_DISABLE"}
    args = [CARTGPS, *map(str, WRITES["process"](survey, folder))]
    result = subprocess.run(args, capture_output=True, env=env)  # bytes: keep every \r
    stderr = result.stderr.decode()
    assert result.returncode == 2 and "Traceback" not in stderr, stderr
    assert "cartgps:" in stderr and "\r" in stderr  # the bar was drawn, into a pipe
    at = stderr.index("cartgps process: error:")
    assert at > 0 and stderr[at - 1] == "\n", repr(stderr[max(0, at - 40) : at])
    assert stderr[at:].rstrip("\n").count("\n") == 0  # one message, alone on its line


# A shell running pytest in the background hands its children SIGINT ignored; Python then
# never raises KeyboardInterrupt. Restore the default, then exec the console script itself.
WITH_CTRL_C = [
    sys.executable,
    "-c",
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
    "os.execv(sys.argv[1], sys.argv[1:])",
]


def read_until(proc, marker, timeout=120.0):
    """Read the child's stderr (a pipe) until ``marker`` appears; return what was read."""
    seen = b""
    deadline = time.monotonic() + timeout
    while marker.encode() not in seen:
        assert time.monotonic() < deadline, seen.decode(errors="replace")
        ready, _, _ = select.select([proc.stderr], [], [], 1.0)
        if ready:
            chunk = os.read(proc.stderr.fileno(), 65536)
            assert chunk, f"exited before {marker!r}: {seen.decode(errors='replace')}"
            seen += chunk
    return seen


@pytest.mark.parametrize("marker", ["gridding", "100/100"])
def test_ctrl_c_is_status_130_one_line_and_nothing_left(tmp_path, survey, marker):
    """SIGINT while the work runs ("gridding") and as the GeoPackage is written ("100/100")."""
    out = tmp_path / "out"
    out.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "TQDM_DISABLE"}
    proc = subprocess.Popen(
        [
            *WITH_CTRL_C,
            CARTGPS,
            "process",
            str(survey),
            "--emi-channel",
            "EM61",
            "--out",
            str(out / "o.gpkg"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    try:
        before = read_until(proc, marker)
        proc.send_signal(signal.SIGINT)
        rest, after = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    stderr = (before + after).decode()
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    at = stderr.index("interrupted")
    line_start = stderr.rfind("\n", 0, at) + 1
    assert stderr[line_start:].strip() == "cartgps process: interrupted", stderr[line_start:]
    assert rest == b""  # no summary line: nothing was written
    assert list(out.iterdir()) == []  # no output, no partial file
    assert list(survey.parent.iterdir()) == [survey]


# --- two runs, one output; partial files of killed runs ------------------------------------


@pytest.fixture
def long_survey(tmp_path):
    """200,000 fixes: long enough that two runs started together overlap in their work."""
    n = 200_000
    rng = np.random.default_rng(3)
    step = np.arange(n)
    path = tmp_path / "long.csv"
    pd.DataFrame(
        {
            "Easting": 500000 + 0.05 * (step % 10000) + rng.normal(0, 0.01, n),
            "Northing": 4100000 + step // 10000 + rng.normal(0, 0.01, n),
            "EM": rng.normal(size=n).round(4),
        }
    ).to_csv(path, index=False)
    return path


def test_two_runs_for_one_output_do_not_both_succeed(tmp_path, long_survey):
    out = tmp_path / "shared.gpkg"
    args = [CARTGPS, "correct", str(long_survey), "--method", "lpf", "--out", str(out)]
    runs = [
        subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=QUIET)
        for _ in range(2)
    ]
    results = [(p.returncode, *p.communicate(timeout=300)) for p in runs]
    results = [(p.returncode, out, err) for p, (_, out, err) in zip(runs, results, strict=True)]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2], results
    (loser,) = [err for code, _, err in results if code == 2]
    assert "Traceback" not in loser and "exists" in loser and str(out) in loser, loser
    assert pyogrio.read_info(out, layer="fixes")["features"] == 200_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.csv", "shared.gpkg"]


def dead_pid():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


@pytest.mark.parametrize("command", ["correct", "simulate", "campaign"])
def test_partial_files_of_killed_runs_are_cleaned(tmp_path, survey, command):
    out = tmp_path / "out"
    out.mkdir()
    folder = out / "campaign" if command == "campaign" else out
    folder.mkdir(exist_ok=True)
    dead = dead_pid()
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    stale = [
        f".o.partial-{dead}.gpkg",
        f".o.partial-{dead}.gpkg-journal",
        f".o_grid_em61.partial-{dead}.tif",
        f".o_grid_em61.partial-{dead}.qml",
        f".o.csv.partial-{dead}",  # the name the CSV writer used before
        f".campaign_index.partial-{dead}.gpkg",
    ]
    kept = [f".o.partial-{alive.pid}.gpkg", f"notes.partial-{dead}.txt", f".x.partial-{dead}x"]
    try:
        for name in stale + kept:
            (folder / name).write_bytes(b"left by a killed run")
        result = run(*WRITES[command](survey, out))
        assert result.returncode == 0, result.stderr
    finally:
        alive.kill()
        alive.wait()
    names = {p.name for p in folder.iterdir()}
    assert names.isdisjoint(stale), sorted(names & set(stale))
    assert set(kept) <= names  # a live run's partial file and files not ours stay


# --- no .aux.xml sidecars ------------------------------------------------------------------


def test_reading_or_writing_leaves_no_aux_xml(tmp_path, survey):
    import geopandas
    import rasterio

    from processing.io import read_geopackage

    out = tmp_path / "o.gpkg"
    result = run(*WRITES["process"](survey, tmp_path))
    assert result.returncode == 0, result.stderr
    for name, _ in pyogrio.list_layers(out):
        pyogrio.read_info(out, layer=name)
        pyogrio.read_dataframe(out, layer=name)
    geopandas.read_file(out, layer="fixes")
    with sqlite3.connect(out) as db:
        rasters = db.execute(
            "SELECT table_name FROM gpkg_contents WHERE data_type = '2d-gridded-coverage'"
        ).fetchall()
    assert rasters
    for (table,) in rasters:
        with rasterio.open(f"GPKG:{out}:{table}") as src:
            src.read(1)
    with rasterio.open(out) as src:
        assert src.read(1).shape[0] > 10  # one grid: the file opens as that raster
    for tif in tmp_path.glob("*.tif"):
        with rasterio.open(tif) as src:
            src.read(1)
    back = read_geopackage(out)
    assert back.metadata["parameters"]["command"] == "process"
    assert back.metadata["input_sha256"] and back.metadata["cartgps_version"]
    assert sorted(p.name for p in tmp_path.rglob("*.aux.xml")) == []
    # the written GeoPackage as the input of another run
    again = run("correct", out, "--layer", "fixes", "--out", tmp_path / "again.gpkg")
    assert again.returncode == 0, again.stderr
    read_geopackage(tmp_path / "again.gpkg")
    sidecars = sorted(p.name for p in tmp_path.rglob("*.aux.xml"))
    assert sidecars == []
    # the provenance is GeoPackage content of its own, not GDAL dataset metadata
    assert not pyogrio.read_info(out, layer="fixes").get("dataset_metadata")
    with sqlite3.connect(out) as db:
        extension = db.execute(
            "SELECT table_name, scope FROM gpkg_extensions WHERE extension_name = ?",
            ("cartgps_provenance",),
        ).fetchall()
    assert extension == [("cartgps_provenance", "write-only")]  # readers lose nothing


def test_debian_gdal_reads_the_provenance_table_without_a_word(tmp_path, survey):
    """GDAL 3.6 (QGIS 3.22 LTR) must neither warn about the extension nor list its table."""
    out = tmp_path / "o.gpkg"
    assert run("correct", survey, "--out", out).returncode == 0
    done = subprocess.run(
        ["/usr/bin/ogrinfo", "-al", "-so", str(out)], capture_output=True, text=True, check=True
    )
    text = done.stdout + done.stderr
    assert "Warning" not in text and "ERROR" not in text, text
    assert "cartgps_provenance" not in text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "o.gpkg"]
