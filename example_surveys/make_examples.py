"""Rebuild the example surveys: ``python example_surveys/make_examples.py``.

Deterministic: the same seed gives the same files byte for byte. See README.md here.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pyproj

from processing.simulation import BuriedTarget, realistic_survey

HERE = Path(__file__).resolve().parent
#: A field in UTM zone 16N (EPSG:32616); passes run 30° east of north.
CRS = "EPSG:32616"
ORIGIN = (500120.0, 4400450.0)
AZIMUTH = 30.0
START = pd.Timestamp("2024-05-14T14:02:00Z")
FIELD = (65.0, 2.0)  # Earth's field inclination, declination (degrees)
#: Buried objects (layout frame: along the passes, across them, from pass 1's start).
TARGETS = (
    BuriedTarget(1.6, 0.75, 0.75, 10.0, 20.0, 0.0, 270.0, 0.4),  # report Table 1, sim. 1
    BuriedTarget(5.5, 1.0, 0.75, 10.0, 50.0, 0.0, 270.0, 0.8),  # report Table 1, sim. 5
    BuriedTarget(3.0, 2.75, 0.4, 5.0, 25.0, -45.0, 330.0, 0.3),  # shallow and strong ...
    BuriedTarget(3.8, 2.75, 0.7, 6.0, 30.0, 0.0, 0.0, 0.3),  # ... with a deeper neighbour
    BuriedTarget(6.5, 3.25, 0.5, 4.0, 2.0, -60.0, 240.0, 0.05),  # clutter: m1 > m2
)


def survey():
    """The example survey, simulated."""
    return realistic_survey(
        sigma2=1e-4,
        seed=1,
        azimuth=AZIMUTH,
        origin=ORIGIN,
        n_passes=8,
        pass_length=8.0,
        antenna_height=1.2,
        targets=TARGETS,
        attitude=True,
        field=FIELD,
        crs=CRS,
    )


def write_csv(sim):
    """The survey, its truth and its targets as CSV."""
    data = sim.data.copy()
    data.insert(
        3,
        "time_utc",
        (START + pd.to_timedelta(data["time"], unit="s"))
        .dt.strftime("%Y-%m-%dT%H:%M:%S.%fZ")
        .str.slice(0, 23)
        + "Z",
    )
    data = data.drop(columns="time")
    data.to_csv(HERE / "realistic_survey.csv", index=False, float_format="%.4f")
    truth = sim.truth.copy()
    truth.to_csv(HERE / "realistic_survey_truth.csv", index=False, float_format="%.5f")
    sim.targets.to_csv(HERE / "realistic_survey_targets.csv", index=False, float_format="%.5f")


def write_xyz(sim):
    """Geosoft XYZ: `/` header, one `Line N` block per pass, `*` where a value is missing."""
    data = sim.data
    names = ["X", "Y", "Z", "TIME", "EM61", "MAG", "ROLL", "PITCH", "HEADING"]
    cols = ["easting", "northing", "elevation", "time", "EM61", "MAG", "roll", "pitch", "heading"]
    lines = [
        "/ cartgps example survey (simulated), WGS 84 / UTM zone 16N (EPSG:32616)",
        "/ X, Y, Z in m; TIME in s from 2024-05-14T14:02:00Z; EM61 in mV; MAG in nT;",
        "/ ROLL, PITCH, HEADING in degrees",
        "/ " + " ".join(f"{n:>12}" for n in names),
    ]
    rng = np.random.default_rng(5)
    dropped = set(rng.choice(len(data), 3, replace=False).tolist())  # a few missing readings
    for line, block in data.groupby("line", sort=False):
        lines.append(f"Line {int(line)}")
        for i, row in block[cols].iterrows():
            vals = [f"{v:12.4f}" for v in row.to_numpy(float)]
            if i in dropped:
                vals[4] = f"{'*':>12}"
            lines.append("  " + " ".join(vals))
    (HERE / "realistic_survey.xyz").write_text("\n".join(lines) + "\n", encoding="ascii")


def _nmea(body):
    checksum = 0
    for ch in body:
        checksum ^= ord(ch)
    return f"${body}*{checksum:02X}"


def _dm(value, degree_digits):
    deg = int(abs(value))
    minutes = (abs(value) - deg) * 60
    return f"{deg:0{degree_digits}d}{minutes:08.5f}"


def write_nmea(sim):
    """The fixes as an NMEA 0183 log (GGA, with RMC for the date); two fixes of quality 0."""
    to_geo = pyproj.Transformer.from_crs(CRS, "EPSG:4326", always_xy=True)
    lon, lat = to_geo.transform(sim.data["easting"].to_numpy(), sim.data["northing"].to_numpy())
    out = []
    lost = {120, 121}  # the receiver loses its fix: quality 0, stale position
    for i, (t, la, lo, z) in enumerate(
        zip(sim.data["time"], lat, lon, sim.data["elevation"], strict=True)
    ):
        stamp = START + pd.Timedelta(seconds=float(t))
        hms = stamp.strftime("%H%M%S.") + f"{stamp.microsecond // 10000:02d}"
        ns, ew = ("N" if la >= 0 else "S"), ("E" if lo >= 0 else "W")
        quality = 0 if i in lost else 4
        if i in lost:
            la, lo = lat[119], lon[119]
        out.append(
            _nmea(
                f"GPGGA,{hms},{_dm(la, 2)},{ns},{_dm(lo, 3)},{ew},{quality},14,0.7,"
                f"{z:.3f},M,-33.9,M,1.0,0000"
            )
        )
        if i % 10 == 0:
            date = stamp.strftime("%d%m%y")
            out.append(
                _nmea(f"GPRMC,{hms},A,{_dm(la, 2)},{ns},{_dm(lo, 3)},{ew},0.9,30.0,{date},,,R")
            )
    (HERE / "realistic_survey.nmea").write_text("\r\n".join(out) + "\r\n", encoding="ascii")


def main():
    """Write every example file."""
    sim = survey()
    write_csv(sim)
    write_xyz(sim)
    write_nmea(sim)
    print(f"wrote {len(sim.data)} fixes to {HERE}")


if __name__ == "__main__":
    main()
