"""Shared fixtures: seeded data, the shared real surveys, an artefacts folder."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from processing import Survey

ROOT = Path(__file__).resolve().parents[1]


def _shared():
    """The project's shared/ folder (the real surveys).

    It sits beside the repository on the developers' machines and in CI; a clone
    made elsewhere (e.g. ``git clone . "$(mktemp -d)"``) finds it beside the
    repository it was cloned from. ``CARTGPS_SHARED`` overrides both.
    """
    places = [os.environ.get("CARTGPS_SHARED"), ROOT.parent / "shared"]
    origin = subprocess.run(
        ["git", "-C", str(ROOT), "config", "--get", "remote.origin.url"],
        capture_output=True,
        text=True,
        check=False,
    ).stdout.strip()
    if origin and "://" not in origin:  # a local clone: origin is a path
        places.append((ROOT / origin).resolve().parent / "shared")
    for place in places:
        if place and (Path(place) / "real_surveys").is_dir():
            return Path(place)
    return ROOT.parent / "shared"


SHARED = _shared()
REAL = SHARED / "real_surveys"
ARTIFACTS = ROOT / "artifacts"


@pytest.fixture
def artifacts():
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


@pytest.fixture
def small_survey():
    """A short zig-zag track with two rows lacking a fix and some carried columns."""
    rng = np.random.default_rng(7)
    n = 40
    east = 500000.0 + 0.05 * np.arange(n) + rng.normal(scale=0.01, size=n)
    north = 4000000.0 + rng.normal(scale=0.01, size=n)
    has_fix = np.ones(n, bool)
    has_fix[[5, 17]] = False
    east_in = np.where(has_fix, east, np.nan)
    north_in = np.where(has_fix, north, np.nan)
    table = pd.DataFrame(
        {
            "Easting": east_in,
            "Northing": north_in,
            "EM61": rng.normal(size=n),
            "Operator": ["ann" if i % 2 else "bob" for i in range(n)],
            "Count": np.arange(n, dtype=np.int64),
        }
    )
    fixes = pd.DataFrame({"easting": east_in, "northing": north_in, "has_fix": has_fix})
    return Survey(
        fixes, table=table, crs="EPSG:32616", roles={"easting": "Easting", "northing": "Northing"}
    )
