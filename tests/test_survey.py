import numpy as np
import pandas as pd
import pytest

from processing import ColumnError, Survey, TooFewFixesError, ValueRangeError


def make(east, north, has_fix=True, **kw):
    fixes = pd.DataFrame({"easting": east, "northing": north, "has_fix": has_fix})
    return Survey(fixes, table=pd.DataFrame({"E": east}), crs=kw.pop("crs", "EPSG:32616"), **kw)


def test_rows_without_a_fix_are_kept_and_flagged():
    s = make([0.0, np.nan, 1.0, 2.0], [0.0, 1.0, 0.0, np.inf])
    assert len(s) == 4 and s.n_fixes == 2
    assert s.has_fix.tolist() == [True, False, True, False]
    # a row flagged without a fix never keeps a stray coordinate
    assert np.isnan(s.northing[1]) and np.isnan(s.easting[3])


def test_fewer_than_two_fixes_is_a_clear_error():
    with pytest.raises(TooFewFixesError, match="at least two are needed"):
        make([0.0, np.nan], [0.0, np.nan], source="a.csv")


def test_geographic_crs_is_refused():
    with pytest.raises(ValueRangeError, match="projected CRS"):
        make([0.0, 1.0], [0.0, 1.0], crs="EPSG:4326")


def test_missing_canonical_column():
    with pytest.raises(ColumnError, match="'northing'"):
        Survey(
            pd.DataFrame({"easting": [0.0, 1.0], "has_fix": True}),
            table=pd.DataFrame({"a": [1, 2]}),
            crs="EPSG:32616",
        )


def test_channels_are_the_numeric_columns_no_role_took():
    fixes = pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "has_fix": True})
    table = pd.DataFrame(
        {
            "E": [0.0, 1.0],
            "N": [0.0, 0.0],
            "EM61": [1.0, 2.0],
            "Op": ["a", "b"],
            "ok": [True, False],
        }
    )
    s = Survey(fixes, table=table, crs="EPSG:32616", roles={"easting": "E", "northing": "N"})
    assert s.channels == ["EM61"]
