"""Eq. 1-4 against hand-computed values."""

import math

import numpy as np
from numpy.testing import assert_allclose

from saropt.world.sensor import (
    Sensor,
    apply_scan,
    perception_mask,
    sigma_field,
    sigma_of_distance,
    stencil,
)


def test_sigma_at_robot_cell_is_eta():
    assert_allclose(sigma_of_distance(0.0, 6, 0.1), 0.1)
    assert_allclose(sigma_of_distance(0.0, 4, 0.3), 0.3)


def test_sigma_inside_field_hand_value():
    # r = sqrt(2), r_p = 4, eta = 0.3: 1 - 0.7 * exp(-sqrt 2) * (1 - sign(-))/2 = 1 - 0.7 e^-1.414
    assert_allclose(sigma_of_distance(math.sqrt(2), 4, 0.3), 1 - 0.7 * math.exp(-math.sqrt(2)))


def test_sigma_at_exact_radius_is_half_contribution():
    # sign(0) = 0 -> (1 - 0) / 2 = 1/2
    assert_allclose(sigma_of_distance(4.0, 4, 0.3), 1 - 0.7 * math.exp(-4) / 2)


def test_sigma_beyond_radius_is_one():
    assert sigma_of_distance(4.0001, 4, 0.3) == 1.0
    assert sigma_of_distance(10.0, 4, 0.3) == 1.0


def test_stencil_is_the_perception_field():
    st = stencil(4.0, 0.3)
    r = np.hypot(st.dx, st.dy)
    assert (r <= 4).all()
    # cells with dx^2 + dy^2 <= 16: count by hand-rolled loop
    count = sum(1 for a in range(-4, 5) for b in range(-4, 5) if a * a + b * b <= 16)
    assert len(st.dx) == count == 49
    assert_allclose(st.log_sigma, np.log(st.sigma))


def test_scan_multiplies_uncertainty_and_products_of_robots():
    shape = (9, 7)
    z = np.full(shape, 0.8)
    s1, s2 = Sensor(3, 0.1), Sensor(2, 0.5)
    p1, p2 = (2, 3), (4, 3)
    apply_scan(z, p1, s1)
    apply_scan(z, p2, s2)
    expected = 0.8 * sigma_field(shape, p1, s1) * sigma_field(shape, p2, s2)  # eq. 1-2
    assert_allclose(z, expected)
    # the robot's own cell: 0.8 * eta1 * sigma_2(r = 2, r_p = 2) = 0.8 * 0.1 * (1 - 0.5 e^-2 / 2)
    assert_allclose(z[2, 3], 0.8 * 0.1 * (1 - 0.5 * math.exp(-2) / 2))


def test_scan_near_the_border_clips():
    z = np.ones((5, 5))
    apply_scan(z, (0, 0), Sensor(2.5, 0.2))
    assert_allclose(z[0, 0], 0.2)
    assert z[4, 4] == 1.0
    mask = perception_mask((5, 5), (0, 0), 2.5)
    assert mask.sum() == sum(1 for a in range(5) for b in range(5) if a * a + b * b <= 6.25)
    assert ((z < 1) == mask).all()
