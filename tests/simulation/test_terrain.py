"""Tests of processing.simulation._terrain: the ground surface, cart attitude and mast offset."""

import numpy as np
import pytest

from processing import SurveyError
from processing.simulation import (
    DEFAULT_BUMPS,
    Bump,
    Terrain,
    antenna_offset,
    cart_attitude,
    terrain_upward,
)
from processing.simulation import _terrain as terrain

FLAT = Terrain(grade_along=0.0, grade_across=0.0, undulation=0.0, bumps=())


def test_terrain_is_plane_plus_undulation_plus_bumps():
    plane = Terrain(datum=2.0, grade_along=0.1, grade_across=-0.2, undulation=0.0, bumps=())
    along, across = np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, -1.0])
    np.testing.assert_allclose(plane.upward(along, across), 2.0 + 0.1 * along - 0.2 * across)
    wavy = Terrain(grade_along=0, grade_across=0, undulation=0.01, wavelength=4.0, bumps=())
    assert float(wavy.upward(1.0, 0.0)) == pytest.approx(0.01)  # sin(pi/2) cos(0)
    assert float(wavy.upward(1.0, 2.0)) == pytest.approx(-0.01)  # cos(pi)
    bump = Bump(1.0, 0.5, height=0.06, width=0.1)
    mound = Terrain(grade_along=0, grade_across=0, undulation=0, bumps=(bump,))
    assert float(mound.upward(1.0, 0.5)) == pytest.approx(0.06)
    # Gaussian: half height at the half width of 1.1774 sigma
    assert float(mound.upward(1.0 + 0.1 * np.sqrt(2 * np.log(2)), 0.5)) == pytest.approx(0.03)
    assert len(DEFAULT_BUMPS) == 4 and Terrain().bumps == DEFAULT_BUMPS


def test_terrain_upward_places_the_layout_by_azimuth_and_origin():
    ramp = Terrain(grade_along=0.1, grade_across=0.0, undulation=0, bumps=())
    # along = east by default; along = north for azimuth 0; origin shifts it
    assert float(terrain_upward(2.0, 0.0, ramp)) == pytest.approx(0.2)
    assert float(terrain_upward(0.0, 2.0, ramp, azimuth=0.0)) == pytest.approx(0.2)
    assert float(terrain_upward(12.0, 5.0, ramp, origin=(10.0, 5.0))) == pytest.approx(0.2)
    assert float(terrain_upward(3.0, 1.0, FLAT)) == 0.0


def test_cart_attitude_on_a_flat_ground_is_level():
    roll, pitch, up = cart_attitude([0.0, 1.0], [0.0, 2.0], [0.0, 135.0], lambda e, n: 0 * e + 0.3)
    np.testing.assert_allclose(roll, 0, atol=1e-12)
    np.testing.assert_allclose(pitch, 0, atol=1e-12)
    np.testing.assert_allclose(up, 0.3)


def test_cart_attitude_pitch_and_antenna_offset_directions():
    def ramp(easting, northing):  # rises eastwards, 20 cm per metre
        return 0.2 * np.asarray(easting)

    roll, pitch, _ = cart_attitude([0.0, 0.0], [0.0, 0.0], [90.0, 270.0], ramp)
    np.testing.assert_allclose(pitch, [np.degrees(np.arctan(0.2)), -np.degrees(np.arctan(0.2))])
    np.testing.assert_allclose(roll, 0, atol=1e-12)
    # nose up while heading east: the mast leans back (west)
    de, dn, du = antenna_offset(roll[:1], pitch[:1], [90.0], 1.0)
    assert de[0] == pytest.approx(-np.sin(np.arctan(0.2)))
    assert dn[0] == pytest.approx(0, abs=1e-12)
    assert du[0] == pytest.approx(np.cos(np.arctan(0.2)))


def test_antenna_offset_is_the_mast_when_level_and_keeps_its_length():
    de, dn, du = antenna_offset([0.0], [0.0], [37.0], 1.4)
    np.testing.assert_allclose([de[0], dn[0], du[0]], [0.0, 0.0, 1.4], atol=1e-12)
    rng = np.random.default_rng(0)
    roll, pitch, heading = (
        rng.uniform(-20, 20, 50),
        rng.uniform(-20, 20, 50),
        rng.uniform(0, 360, 50),
    )
    de, dn, du = antenna_offset(roll, pitch, heading, 1.4)
    np.testing.assert_allclose(np.sqrt(de**2 + dn**2 + du**2), 1.4)


def test_bad_cart_and_mast_parameters():
    with pytest.raises(SurveyError, match="wheel_track must be finite and > 0"):
        cart_attitude([0.0], [0.0], [0.0], lambda e, n: e, wheel_track=0.0)
    with pytest.raises(SurveyError, match="antenna_height must be finite and >= 0"):
        antenna_offset([0.0], [0.0], [0.0], antenna_height=-1.0)


def test_terrain_names_are_the_package_exports():
    """The terrain model lives in processing.simulation._terrain, reached through the package."""
    assert terrain.Terrain is Terrain
    assert terrain.cart_attitude is cart_attitude
    assert terrain.antenna_offset is antenna_offset
    assert terrain.terrain_upward is terrain_upward
    assert terrain.Bump is Bump
