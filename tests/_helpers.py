"""Helpers shared by the tests: paths, the real surveys, the report's dipole set-up, the kernel.

Tests import these (``from _helpers import REAL``); no test imports another test module.
"""

import json
import socket
import subprocess
import sys
from functools import reduce
from pathlib import Path

import numpy as np
from scipy import signal

#: The repository.
ROOT = Path(__file__).resolve().parents[1]
#: Small committed files the tests read (tests/data/README.md says where each comes from).
DATA = ROOT / "tests" / "data"
#: Real field files, copied from shared/real_surveys with their licences.
REAL = DATA / "real_surveys"
#: Where tests leave figures and files worth looking at (not committed).
ARTIFACTS = ROOT / "artifacts"
#: The Jupyter kernel the notebooks run on (the venv's own, installed by ``ensure_kernel``).
KERNEL = "python3"


def ensure_kernel():
    """Install the venv's ``python3`` kernelspec (inside sys.prefix: no global state)."""
    spec = Path(sys.prefix) / "share" / "jupyter" / "kernels" / KERNEL / "kernel.json"
    if not spec.is_file() or json.loads(spec.read_text())["argv"][0] != sys.executable:
        subprocess.run(
            [sys.executable, "-m", "ipykernel", "install", "--sys-prefix", "--name", KERNEL],
            check=True,
            capture_output=True,
        )


# The dipole tests' set-up: the report's Table 1 and its survey geometry.

#: The report's Table 1 (EMI: all six; magnetics: 1 to 4 use the axis and d only), with
#: the report's (θ, φ_m) turned into axis_inclination = θ − 90° and
#: axis_azimuth = (90° − φ_m) mod 360° (docs/conventions.md, "The report's angles"):
#: θ = 90°, φ_m = 90° is a horizontal axis along the passes (north); θ = 0 vertical.
TABLE_1 = [
    dict(m1=10.0, m2=20.0, axis_inclination=0.0, axis_azimuth=0.0, depth=0.75),  # θ 90, φ 90
    dict(m1=10.0, m2=50.0, axis_inclination=-90.0, axis_azimuth=90.0, depth=0.75),  # θ 0, φ 0
    dict(m1=10.0, m2=50.0, axis_inclination=-90.0, axis_azimuth=0.0, depth=0.75),  # θ 0, φ 90
    dict(m1=10.0, m2=50.0, axis_inclination=0.0, axis_azimuth=90.0, depth=0.75),  # θ 90, φ 0
    dict(m1=10.0, m2=50.0, axis_inclination=0.0, axis_azimuth=0.0, depth=0.75),  # θ 90, φ 90
    dict(m1=10.0, m2=100.0, axis_inclination=0.0, axis_azimuth=0.0, depth=0.75),  # θ 90, φ 90
]
#: EM61 bottom coil height above ground (m); depths are below the ground.
EMI_HEIGHT = 0.4
MAG_HEIGHT = 0.3
FIELD = dict(field_inclination=65.0, field_declination=-4.0)


def report_grid(half_east=1.5, north=(-2.5, 2.5)):
    """The report's sampling: 0.05 m down-track (northing), 0.5 m between passes."""
    grid_easting = np.arange(-half_east, half_east + 1e-9, 0.5)
    grid_northing = np.arange(north[0], north[1] + 1e-9, 0.05)
    east, north_ = np.meshgrid(grid_easting, grid_northing)
    return grid_easting, grid_northing, east, north_


def unit_axis(axis_inclination, axis_azimuth):
    """Unit vector (east, north, up) of a target axis (degrees: below the horizontal,
    positive down; clockwise from north)."""
    i, a = np.radians(axis_inclination), np.radians(axis_azimuth)
    return np.array([np.cos(i) * np.sin(a), np.cos(i) * np.cos(a), -np.sin(i)])


# Brute-force loops written straight from the report's filter definitions.


def brute_lowpass(x, k, window):
    """Loop form of the report's LPF: centred window, shrunk symmetrically at ends and gaps."""
    x = np.asarray(x, float)
    out = np.full_like(x, np.nan)
    for i in range(len(x)):
        if not np.isfinite(x[i]):
            continue
        h = k // 2
        while h > 0 and (
            i - h < 0 or i + h >= len(x) or not np.all(np.isfinite(x[i - h : i + h + 1]))
        ):
            h -= 1
        n = 2 * h + 1
        w = {
            "rectangular": np.ones(n),
            "triangular": signal.windows.triang(n),
            "hamming": np.hamming(n) if n > 1 else np.ones(1),
        }[window]
        out[i] = np.dot(w / w.sum(), x[i - h : i + h + 1])
    return out


def brute_linear_predictive(x, k):
    """Loop form of section 3.1.2: LS line through the current and previous k points."""
    x = np.asarray(x, float)
    out = np.full_like(x, np.nan)
    start = 0
    for i in range(len(x)):
        if not np.isfinite(x[i]):
            start = i + 1
            continue
        lo = max(start, i - k)
        m = np.arange(lo, i + 1, dtype=float)
        z = x[lo : i + 1]
        if len(m) < 3:
            out[i] = x[i]
            continue
        # alpha0 = COV[m, z] / var(m), beta0 = mean(z) - alpha0 mean(m)  (the report's formulas)
        alpha = np.mean((m - m.mean()) * (z - z.mean())) / np.var(m)
        beta = z.mean() - alpha * m.mean()
        out[i] = alpha * i + beta
    return out


# Synthetic NMEA sentences and Geonics logger records, byte for byte as the loggers write them.


def nmea(body):
    """A sentence with its checksum."""
    checksum = reduce(lambda a, c: a ^ ord(c), body, 0)
    return f"${body}*{checksum:02X}"


def gga(hhmmss, lat="4530.00000", lon="07530.00000", quality=1, talker="GP"):
    return nmea(f"{talker}GGA,{hhmmss},{lat},N,{lon},W,{quality},09,0.9,075.0,M,-34.0,M,,")


def rmc(hhmmss, ddmmyy, lat="4530.00000", lon="07530.00000"):
    return nmea(f"GPRMC,{hhmmss},A,{lat},N,{lon},W,0.1,90.0,{ddmmyy},,,A")


def logger_records(sentence, counter):
    chunks = [sentence[i : i + 22] for i in range(0, len(sentence), 22)]
    out = [("@" if k == 0 else "#") + c.ljust(22) for k, c in enumerate(chunks)]
    return out + ["!" + str(counter).rjust(22)]


def em31_reading(read1, read2, counter, flag=0x86):
    return (
        "T" + chr(flag) + f"{read1:+05d}"[-5:] + f"{read2:+05d}"[-5:] + " " + str(counter).rjust(10)
    )


def write_r31(path, body):
    head = ["EM31MK2 W221GPS0000   3", "H SYNTH      1.000", "L0", "Z11042017 18:15:45"]
    path.write_bytes(("\r\n".join(r.ljust(23) for r in head + body) + "\r\n").encode("latin-1"))
    return path


def em61_array_excerpt(path, rows_per_sensor=400):
    """The first ``rows_per_sensor`` readings of each sensor on the real EM61-MK2 array's
    morning strip (about 44 m of it at 0.11 m), written to ``path`` unchanged otherwise.

    The whole file takes minutes in ``process`` (hundreds of anomalies); an excerpt of the
    same three-sensor swath keeps a real-file run to seconds.
    """
    import pandas as pd

    table = pd.read_csv(REAL / "em61mk2_array_export" / "S1GSV0125.csv")
    morning = table[table.Line.str.startswith("Livs0125a")]
    morning.groupby("Line", sort=False).head(rows_per_sensor).to_csv(path, index=False)
    return path


def free_port():
    """A TCP port on 127.0.0.1 that nothing listens on (now)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
