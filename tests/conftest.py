"""Shared fixtures: seeded data, the real surveys in tests/data, an artefacts folder."""

import numpy as np
import pandas as pd
import pytest
from _helpers import ARTIFACTS

from processing import Survey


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
