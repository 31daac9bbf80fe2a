"""Victims: health eq. 5-6 by hand, random walk statistics and rules."""

import numpy as np
from numpy.testing import assert_allclose

from saropt.world.victims import health_step, walk_step


def test_health_stable_branch():
    assert_allclose(health_step(np.array([50.0, 30.0]), 0.25, 1 / 60, 1.0, 30), [49.75, 29.75])


def test_health_critical_branch_hand_value():
    # h = 12 < 30: dh = 12/60 - 1 = -0.8
    assert_allclose(health_step(np.array([12.0]), 0.25, 1 / 60, 1.0, 30), [11.2])


def test_health_floors_at_zero_and_never_rises():
    h = np.linspace(0, 100, 101)
    for _ in range(200):
        new = health_step(h, 0.25, 1 / 60, 1.0, 30)
        assert (new <= h).all() and (new >= 0).all()
        h = new
    assert (h == 0).any()


def test_stay_frequency_matches_p_s():
    rng = np.random.default_rng(3)
    obst = np.zeros((40, 40), dtype=bool)
    stays = 0
    trials = 20000
    pos = np.array([[20, 20]])
    for _ in range(trials):
        new = walk_step(pos, np.array([True]), obst, 0.6, rng)
        stays += int((new == pos).all())
    freq = stays / trials
    # binomial standard error sqrt(.6 * .4 / 20000) = 0.0035; allow 4 sigma
    assert abs(freq - 0.6) < 0.014


def test_walk_respects_obstacles_other_victims_and_moves_to_neighbours():
    rng = np.random.default_rng(0)
    obst = np.zeros((6, 6), dtype=bool)
    obst[2, :] = True
    obst[2, 5] = False
    pos = np.array([[0, 0], [1, 1], [4, 4]])
    for _ in range(500):
        new = walk_step(pos, np.ones(3, dtype=bool), obst, 0.3, rng)
        assert (np.abs(new - pos).max(axis=1) <= 1).all()
        assert not obst[new[:, 0], new[:, 1]].any()
        assert len({tuple(p) for p in new}) == 3
        pos = new


def test_deceased_victims_do_not_move():
    rng = np.random.default_rng(1)
    obst = np.zeros((5, 5), dtype=bool)
    pos = np.array([[2, 2]])
    for _ in range(50):
        assert (walk_step(pos, np.array([False]), obst, 0.0, rng) == pos).all()
