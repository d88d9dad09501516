"""Coverage: the swept area against a brute-force raster, gaps where a pass is missing.

Every test here fails on the code before coverage existed (no ``survey_coverage``).
"""

import numpy as np
import pandas as pd
import pytest
import shapely
from _helpers import REAL, em61_array_excerpt

from processing.anomalies import default_footprint, survey_coverage, swath
from processing.io import read_survey
from processing.simulation import realistic_survey


def brute_swath_cells(passes, footprint, cell):
    """Cells (centres) covered by a flat-capped, round-joined swath, straight from geometry.

    A cell is covered when it projects onto some segment of a pass within footprint/2 of
    it, or lies in a round join: within footprint/2 of an interior vertex, beyond the end
    of the segment before it and before the start of the segment after it (the sector
    the sensor sweeps turning there). Flat caps: nothing beyond a pass's first or last fix.
    """
    r = footprint / 2
    allpts = np.vstack(passes)
    lo, hi = allpts.min(0) - footprint, allpts.max(0) + footprint
    ge = np.arange(lo[0], hi[0], cell) + cell / 2
    gn = np.arange(lo[1], hi[1], cell) + cell / 2
    e, n = np.meshgrid(ge, gn)
    covered = np.zeros(e.shape, dtype=bool)
    for pts in passes:
        ts = []
        for (ae, an), (be, bn) in zip(pts[:-1], pts[1:], strict=True):
            de, dn = be - ae, bn - an
            t = ((e - ae) * de + (n - an) * dn) / (de * de + dn * dn)
            perp = np.abs((e - ae) * dn - (n - an) * de) / np.hypot(de, dn)
            covered |= (t >= 0) & (t <= 1) & (perp <= r)
            ts.append(t)
        for k, (ve, vn) in enumerate(pts[1:-1]):
            covered |= (np.hypot(e - ve, n - vn) <= r) & (ts[k] >= 1) & (ts[k + 1] <= 0)
    return covered, cell * cell


def test_swath_area_matches_a_brute_force_raster():
    rng = np.random.default_rng(7)
    passes = []
    for k in range(4):  # wiggly passes 0.6 m apart, with a bend, sampled at 0.1 m
        along = np.arange(0.0, 6.0, 0.1)
        across = 0.6 * k + 0.05 * np.sin(along * (1 + k)) + 0.4 * (along > 4) * (along - 4)
        passes.append(np.column_stack([along, across + 0.01 * rng.standard_normal(along.size)]))
    footprint = 0.5
    east = np.concatenate([np.r_[p[:, 0], np.nan] for p in passes])
    north = np.concatenate([np.r_[p[:, 1], np.nan] for p in passes])
    area = swath(east, north, footprint=footprint).area
    covered, cell_area = brute_swath_cells(passes, footprint, cell=0.005)
    reference = covered.sum() * cell_area
    # a 5 mm raster resolves the outline to about half a cell over ~50 m of edge: 0.1 m²
    assert area == pytest.approx(reference, rel=0.01)


def test_passes_are_not_joined_across_lines_missing_fixes_or_long_steps():
    along = np.arange(0.0, 10.01, 0.1)
    east = np.concatenate([along, along])
    north = np.concatenate([np.zeros(along.size), np.full(along.size, 5.0)])
    line = np.repeat([1, 2], along.size)
    # joined across the line change, the turn from (10, 0) to (0, 5) would add area
    assert swath(east, north, footprint=0.5, labels=[line]).area == pytest.approx(10.0)
    # a 2 m hole in the fixes (no rows at all) is a step longer than the footprint
    keep = (along < 4) | (along > 6)
    area = swath(along[keep], np.zeros(keep.sum()), footprint=0.5).area
    assert area == pytest.approx(0.5 * (3.9 + 3.9), rel=1e-6)


def _centre_share(gaps, start, end):
    """The share of a centre line that lies under the gap polygons."""
    line = shapely.LineString([start, end])
    if len(gaps) == 0:
        return 0.0
    return shapely.union_all(gaps.geometry.to_list()).intersection(line).length / line.length


@pytest.mark.parametrize(
    "azimuth, spacing, seed", [(90.0, 0.5, 1), (35.0, 0.8, 2), (200.0, 0.6, 3)]
)
def test_one_missing_pass_is_one_gap_of_its_area(azimuth, spacing, seed):
    n_passes, length, missing = 7, 12.0, 4
    sim = realistic_survey(
        seed=seed, azimuth=azimuth, pass_spacing=spacing, n_passes=n_passes,
        pass_length=length, detours=(), origin=(5e5, 4.4e6),
    )  # fmt: skip
    east, north = sim.truth["true_easting"].to_numpy(), sim.truth["true_northing"].to_numpy()
    line = sim.data["line"].to_numpy()
    full = survey_coverage(east, north, footprint=spacing, labels=[line])
    assert len(full.gaps) == 0
    assert full.fraction > 0.97
    gone = line == missing
    cut = survey_coverage(
        np.where(gone, np.nan, east), np.where(gone, np.nan, north),
        footprint=spacing, labels=[line],
    )  # fmt: skip
    assert len(cut.gaps) == 1
    on_line = sim.truth[(line == missing) & (sim.truth["true_state"] == "forward")]
    start = on_line[["true_easting", "true_northing"]].to_numpy()[0]
    end = on_line[["true_easting", "true_northing"]].to_numpy()[-1]
    # along the pass, the strip between the neighbours' swath edges, 2 * spacing - footprint
    # wide; beyond its ends the gap runs on into the bays between the turns
    expected = length * (2 * spacing - spacing)
    band = shapely.buffer(shapely.LineString([start, end]), spacing, cap_style="flat")
    gap = cut.gaps.geometry.iloc[0]
    assert gap.intersection(band).area == pytest.approx(expected, rel=0.03)
    assert expected < gap.area < expected + 2 * spacing**2 * 2  # two bays at most
    # the largest circle inside: the strip's width, or a little more in a bay at its end
    assert 0.97 * spacing <= cut.gaps["width_m"].iloc[0] <= 1.5 * spacing
    # the acceptance: >= 90% of the missing pass's centre line under the gap, and
    # <= 5% of the surveyed passes' centre lines
    assert _centre_share(cut.gaps, start, end) >= 0.9
    for k in range(1, n_passes + 1):
        rows = sim.truth[(line == k) & (sim.truth["true_state"] == "forward")]
        pts = rows[["true_easting", "true_northing"]].to_numpy()
        assert _centre_share(full.gaps, pts[0], pts[-1]) <= 0.05
    # the hull keeps the missing pass inside the boundary: the fraction drops by its share
    assert cut.fraction == pytest.approx(full.fraction - expected / cut.boundary.area, abs=0.01)


def test_the_min_gap_area_drops_small_gaps():
    along = np.arange(0.0, 10.01, 0.05)
    east = np.concatenate([along] * 3)
    north = np.repeat([0.0, 0.5, 1.5], along.size)
    line = np.repeat([1, 2, 4], along.size)
    assert len(survey_coverage(east, north, footprint=0.5, labels=[line]).gaps) == 1
    dropped = survey_coverage(east, north, footprint=0.5, labels=[line], min_gap_area=6.0)
    assert len(dropped.gaps) == 0 and dropped.parameters["min_gap_area_m2"] == 6.0


def test_default_footprints_per_instrument(tmp_path):
    r31 = read_survey(REAL / "geonics_em31_sea_ice" / "041118A.R31")
    assert default_footprint(r31)[:2] == (3.66, "instrument default")
    array = read_survey(em61_array_excerpt(tmp_path / "strip.csv"))
    assert default_footprint(array)[:2] == (0.5, "instrument default")
    stn = read_survey(REAL / "g858_magmap_gradiometer" / "Block1.stn")
    assert default_footprint(stn)[:2] == (0.5, "instrument default")
    csv = tmp_path / "plain.csv"
    pd.DataFrame({"easting": [0.0, 1.0], "northing": [0.0, 0.0], "value": [1, 2]}).to_csv(
        csv, index=False
    )
    assert default_footprint(read_survey(csv)) == (0.5, "default", None)


def test_a_real_em61_array_strip_runs_through_coverage(tmp_path):
    survey = read_survey(em61_array_excerpt(tmp_path / "strip.csv"))
    footprint = default_footprint(survey)[0]
    cov = survey_coverage(
        survey.easting, survey.northing, footprint=footprint,
        labels=[survey.get("line"), survey.get("sensor")],
    )  # fmt: skip
    # three sensors' tracks, each its own swath: the union is about three coils wide
    lengths = []
    for s in survey.sensors:
        rows = survey.fixes["sensor"].to_numpy() == s
        e, n = survey.easting[rows], survey.northing[rows]
        lengths.append(np.nansum(np.hypot(np.diff(e), np.diff(n))))
    assert 0.5 * sum(lengths) * footprint < cov.covered.area <= sum(lengths) * footprint * 1.01
    assert 0.0 < cov.fraction <= 1.0


def test_the_coverage_figure_draws_swath_boundary_and_each_gap():
    from cartgps_widgets.plots import coverage_figure, to_png

    along = np.arange(0.0, 10.01, 0.05)
    east = np.concatenate([along] * 3)
    north = np.repeat([0.0, 0.5, 1.5], along.size)
    cov = survey_coverage(east, north, footprint=0.5, labels=[np.repeat([1, 2, 4], along.size)])
    fig = coverage_figure(cov)
    ax = fig.axes[0]
    # the boundary, each part of the swath (two: the passes either side of the gap), one
    # hatched gap
    assert len(ax.patches) == 1 + len(shapely.get_parts(cov.covered)) + 1 == 4
    assert [p.get_hatch() for p in ax.patches].count("////") == 1
    assert "75.0% covered, 1 gaps" in ax.get_title()
    assert to_png(fig)[:4] == b"\x89PNG"
