import numpy as np
import pytest

from processing import SurveyError
from processing.anomalies import GRID_METHODS, grid, pick


@pytest.fixture
def cart_lines():
    """Passes 0.5 m apart sampled every 5 cm, over a smooth field, at UTM-sized coordinates."""
    along = np.arange(0, 6.0001, 0.05)
    e, n = np.meshgrid(along, np.arange(0, 3.0001, 0.5))
    e = e.ravel() + 500000.0
    n = n.ravel() + 4400000.0
    return e, n


def field(e, n):
    return 3.0 * (e - 500000.0) - 2.0 * (n - 4400000.0) + 1.0


@pytest.mark.parametrize("method", GRID_METHODS)
def test_grid_is_north_up_and_reproduces_a_plane(cart_lines, method):
    e, n = cart_lines
    g = grid(e, n, field(e, n), spacing=0.25, method=method, crs="EPSG:32616")
    assert np.all(np.diff(g.easting) > 0) and np.all(np.diff(g.northing) < 0)
    mesh_e, mesh_n = np.meshgrid(g.easting, g.northing)
    ok = np.isfinite(g.values)
    assert ok.mean() > 0.9
    tol = 1e-6 if method != "nearest" else 0.6  # nearest: up to half a pass spacing off
    np.testing.assert_allclose(g.values[ok], field(mesh_e, mesh_n)[ok], atol=tol)
    # the affine transform maps cell (0, 0) to the north-west cell centre
    x, y = g.transform @ (0.5, 0.5)
    assert (x, y) == pytest.approx((g.easting[0], g.northing[0]))


def test_cells_far_from_data_are_masked(cart_lines):
    e, n = cart_lines
    keep = ~((e - 500000 > 2) & (e - 500000 < 4))  # a 2 m hole
    g = grid(e[keep], n[keep], field(e, n)[keep], spacing=0.1, max_distance=0.3)
    mesh_e, _ = np.meshgrid(g.easting - 500000, g.northing)
    assert np.isnan(g.values[(mesh_e > 2.4) & (mesh_e < 3.6)]).all()
    assert np.isfinite(g.values[(mesh_e < 1.5)]).mean() > 0.95


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_slivers_closing_a_ragged_outline_are_masked(method):
    """Passes ending a little short of the outermost two leave slivers metres long.

    A cell inside one sits 5 cm from a zero reading yet took half its value from a
    reading 4 m away (50 of 100): a spurious anomaly the picker found on corrected
    tracks, whose pass ends are ragged. Only cells near the strong reading may show it.
    """
    along = np.round(np.arange(0, 9.951, 0.05), 3)
    passes = np.arange(0, 4.01, 0.5)
    e = np.concatenate([along for _ in passes] + [[10.05, 10.05]]) + 500000.0
    n = np.concatenate([np.full(along.size, y) for y in passes] + [[0.0, 4.0]]) + 4400000.0
    v = np.zeros(e.size)
    v[-1] = 100.0
    g = grid(e, n, v, spacing=0.1, method=method)
    mesh_e, mesh_n = np.meshgrid(g.easting, g.northing)
    away = np.hypot(mesh_e - e[-1], mesh_n - n[-1]) > 0.5
    assert np.nanmax(np.abs(np.where(away, g.values, np.nan))) < 1.0
    # the passes themselves stay gridded, up to their ends
    inside = (mesh_e - 500000.0 <= 9.9) & (mesh_n - 4400000.0 <= 4.0)
    assert np.isfinite(g.values[inside]).all()


def test_bad_grid_parameters():
    with pytest.raises(SurveyError, match="spacing"):
        grid([0, 1, 2], [0, 1, 0], [1, 2, 3], spacing=0)
    with pytest.raises(SurveyError, match="linear, nearest, cubic"):
        grid([0, 1, 2], [0, 1, 0], [1, 2, 3], spacing=0.1, method="kriging")


def test_pick_finds_gaussian_anomalies_where_they_are(cart_lines):
    e, n = cart_lines
    rng = np.random.default_rng(0)
    targets = [(501.2, 1.0, 10.0), (504.0, 2.0, 6.0)]
    values = rng.normal(scale=0.05, size=e.size)
    for te, tn, amp in targets:
        values += amp * np.exp(-((e - 500000 - te + 500) ** 2 + (n - 4400000 - tn) ** 2) / 0.1)
    g = grid(e, n, values, spacing=0.1)
    peaks = pick(g, min_separation=0.5)
    assert len(peaks) == 2
    found = np.column_stack([peaks.easting - 500000, peaks.northing - 4400000])
    np.testing.assert_allclose(found, [(1.2, 1.0), (4.0, 2.0)], atol=0.11)
    assert peaks["value"].is_monotonic_decreasing


def test_grid_sample_interpolates_back(cart_lines):
    e, n = cart_lines
    g = grid(e, n, field(e, n), spacing=0.2)
    pe, pn = e[::37], n[::37]
    np.testing.assert_allclose(g.sample(pe, pn), field(pe, pn), atol=1e-6)


def jittered_site(seed, lines=24, length=40.0):
    """Cart passes 0.5 m apart, 5 cm samples, 2-3 cm of jitter, ragged ends, UTM-sized."""
    rng = np.random.default_rng(seed)
    e, n = [], []
    for i in range(lines):
        start, stop = rng.uniform(0.0, 1.5), length - rng.uniform(0.0, 1.5)
        along = np.arange(start, stop, 0.05)
        e.append(along + rng.normal(0, 0.02, along.size))
        n.append(0.5 * i + rng.normal(0, 0.03, along.size))
    e, n = np.concatenate(e) + 500000.0, np.concatenate(n) + 4400000.0
    keep = ~(np.hypot(e - 500020.0, n - 4400006.0) < 2.0)  # a hole
    e, n = e[keep], n[keep]
    return e, n, np.sin((e - 500000.0) / 3.0) * np.cos((n - 4400000.0) / 2.0)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("max_distance", [0.5, 0.2, None])
def test_tiled_grid_matches_the_untiled_one(seed, max_distance):
    """Tiles with overlap, certified by empty circumcircles: the same triangles, so the
    same linear grid and the same masks (far cells, slivers, the leaning distance)."""
    e, n, v = jittered_site(seed)
    whole = grid(e, n, v, spacing=0.1, max_distance=max_distance, tile=None)
    tiled = grid(e, n, v, spacing=0.1, max_distance=max_distance, tile=4.0)
    assert tiled.parameters["tile"] == 4.0 and whole.parameters["tile"] is None
    np.testing.assert_array_equal(np.isnan(tiled.values), np.isnan(whole.values))
    both = np.isfinite(whole.values)
    assert both.mean() > 0.5
    np.testing.assert_allclose(tiled.values[both], whole.values[both], rtol=0, atol=1e-9)


def test_grid_matches_scipy_linear_interpolation():
    """The barycentric interpolation of the found triangles is scipy's LinearNDInterpolator."""
    from scipy.interpolate import LinearNDInterpolator

    e, n, v = jittered_site(3, lines=6, length=8.0)
    g = grid(e, n, v, spacing=0.1, max_distance=None)
    mesh_e, mesh_n = np.meshgrid(g.easting, g.northing)
    west, south = g.easting[0], g.northing[-1]
    reference = LinearNDInterpolator(np.column_stack([e - west, n - south]), v)(
        mesh_e - west, mesh_n - south
    )
    np.testing.assert_array_equal(np.isnan(g.values), np.isnan(reference))
    ok = np.isfinite(reference)
    np.testing.assert_allclose(g.values[ok], reference[ok], rtol=0, atol=1e-12)


def test_bad_tile():
    e, n, v = jittered_site(0, lines=4, length=4.0)
    with pytest.raises(SurveyError, match="tile"):
        grid(e, n, v, spacing=0.1, tile=-1.0)
    with pytest.raises(SurveyError, match="tile"):
        grid(e, n, v, spacing=0.1, tile="big")
