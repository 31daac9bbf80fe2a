"""The simulation loop: eq. 1-4 reproduced from the outputs, move rules, invariants, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from saropt.world.scenario import parse_scenario
from saropt.world.sensor import Sensor, sigma_field
from saropt.simulation import simulate


def recompute_certainty(rec) -> np.ndarray:
    """1 - z0 * prod over the trajectory rows of sigma_i (the output contract)."""
    scn = rec.scenario
    z = rec.layout.z0.copy()
    shape = z.shape
    for k in range(rec.positions.shape[0]):
        for i, r in enumerate(scn.robots):
            z *= sigma_field(shape, tuple(rec.positions[k, i]), Sensor(r.perception_radius, r.eta))
    return 1.0 - z


def check_moves(rec) -> None:
    obst = rec.layout.obstacles
    p = rec.positions
    assert (np.abs(np.diff(p, axis=0)).max(axis=2) <= 1).all(), "move beyond an 8-neighbour"
    assert not obst[p[..., 0], p[..., 1]].any(), "robot inside an obstacle"


@pytest.mark.parametrize("controller", ["selfish", "exhaustive", "acs"])
def test_certainty_follows_eq_1_to_4(small, controller):
    scn = parse_scenario({**small.model_dump(by_alias=True), "controller": controller})
    rec = simulate(scn)
    assert_allclose(1.0 - rec.final_z, recompute_certainty(rec), atol=1e-9)
    check_moves(rec)
    assert np.all(np.diff(rec.certainty) >= -1e-12)


def test_same_seed_same_run_other_seed_other_run(small):
    a, b = simulate(small), simulate(small)
    assert (a.positions == b.positions).all()
    assert_allclose(a.certainty, b.certainty)
    assert a.detections == b.detections
    other = simulate(parse_scenario({**small.model_dump(by_alias=True), "seed": 6}))
    assert not (other.layout.obstacles == a.layout.obstacles).all() or \
        not (other.positions == a.positions).all()


def test_detection_is_first_shared_cell(small):
    rec = simulate(parse_scenario({**small.model_dump(by_alias=True), "steps": 60}))
    # (victim, robot) -> the first step at which they share a cell, from the tracks alone
    same = (rec.positions[:, :, None, :] == rec.victim_track[:, None, :, :]).all(axis=-1)  # (T+1, N, V)
    expected = {}
    for k, i, v in zip(*np.nonzero(same)):
        expected.setdefault((int(v), int(i)), int(k))
    assert expected, "the scenario should produce detections"
    got = {(d.victim, d.robot): d.step for d in rec.detections}
    assert len(got) == len(rec.detections)
    assert got == expected
    for d in rec.detections:
        assert d.health == rec.health_track[d.step, d.victim]
    assert rec.found[-1] == len({d.victim for d in rec.detections})


@st.composite
def scenarios(draw):
    w = draw(st.integers(6, 14))
    h = draw(st.integers(6, 14))
    n_rob = draw(st.integers(1, 3))
    cells = [(x, y) for x in range(w) for y in range(h)]
    picks = draw(st.lists(st.sampled_from(cells), min_size=n_rob + 2, max_size=n_rob + 2,
                          unique=True))
    robots = [{"start": list(picks[i]), "perception_radius": draw(st.floats(1.5, 4.0)),
               "eta": draw(st.floats(0.05, 1.0))} for i in range(n_rob)]
    victims = [{"position": list(picks[n_rob]), "health": draw(st.floats(0, 100))}]
    data = {
        "seed": draw(st.integers(0, 10_000)),
        "steps": draw(st.integers(3, 15)),
        "grid": {"width": w, "height": h},
        "obstacles": {"cells": [list(picks[n_rob + 1])], "random_count": draw(st.integers(0, 6))},
        "initial_certainty": {"default": draw(st.floats(0, 1)),
                              "regions": [{"rectangle": [0, 0, 2, 2], "value": draw(st.floats(0, 1))}]},
        "victims": {"placed": victims, "random_count": draw(st.integers(0, 4)),
                    "stay_probability": draw(st.floats(0, 1))},
        "robots": robots,
        "controller": draw(st.sampled_from(["selfish", "exhaustive", "acs"])),
        "solver": "local",
    }
    return parse_scenario(data)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_invariants_on_generated_scenarios(scn):
    rec = simulate(scn)
    c = 1.0 - rec.final_z
    assert (c >= -1e-12).all() and (c <= 1 + 1e-12).all()
    assert np.all(np.diff(rec.certainty) >= -1e-9), "total certainty decreased"
    check_moves(rec)
    assert not rec.layout.obstacles[tuple(rec.victim_positions.T)].any()
    assert (rec.final_health <= rec.layout.victim_health + 1e-12).all()
    assert_allclose(c, recompute_certainty(rec), atol=1e-9)


def test_cell_certainty_never_decreases(small):
    """Per cell, not only in total: record z after each step via a tiny run loop."""
    scn = parse_scenario({**small.model_dump(by_alias=True), "steps": 1})
    prev = None
    for steps in range(1, 8):
        rec = simulate(parse_scenario({**scn.model_dump(by_alias=True), "steps": steps}))
        c = 1 - rec.final_z
        if prev is not None:
            assert (c >= prev - 1e-12).all()
        prev = c
