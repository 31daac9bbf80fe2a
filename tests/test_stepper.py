"""The stepper Simulation: simulate() unchanged by the refactor, the walk, the step API."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from conftest import small_scenario
from hypothesis import given, settings
from hypothesis import strategies as st

from saropt.errors import InputError
from saropt.world.grid import free_neighbours
from saropt.world.scenario import default_scenario, parse_scenario
from saropt.simulation import MOVES, Simulation, SimulationError, simulate
from saropt.world.victims import neighbour_table, walk_step

# Digests of simulate()'s integer outputs and two sums, recorded with the loop as it was
# before the physics moved into Simulation (commit f799d52): positions, victims' cells,
# found, deceased, conflict, and the (victim, robot, step) of every detection.
GOLDEN = {
    "small_selfish": ("beeeb2589f2d837062303c40e327587d", 97.03382627860003, 3777.599288836358),
    "small_coop_tau0": ("66251f52cc70edd5be13d9b992b479d6", 88.47261404431354, 3165.100873959068),
    "default_selfish": ("395e6e9e75195631c5143818e422d689", 935.2684253131802, 149870.4046889276),
}


def _unfrozen(data: dict) -> dict:
    """The loop before the refactor let health decay after detection."""
    return {**data, "victims": {**data.get("victims", {}), "health_freezes_on_detection": False}}


def golden_scenario(name: str):
    if name == "small_selfish":
        return parse_scenario(_unfrozen(small_scenario()))
    if name == "small_coop_tau0":
        return parse_scenario(_unfrozen(small_scenario(controller="cooperative", steps=20, supervisor={
            "tau_int": 0, "horizon": 3, "time_limit_s": 5})))
    return parse_scenario(_unfrozen({**default_scenario().model_dump(by_alias=True), "controller": "selfish",
                                     "seed": 0}))  # the golden values are those of seed 0


@pytest.mark.parametrize("name", list(GOLDEN))
def test_simulate_outputs_are_those_of_the_loop_before_the_refactor(name):
    rec = simulate(golden_scenario(name))
    h = hashlib.sha256()
    for arr in (rec.positions, rec.victim_track, rec.found, rec.deceased, rec.conflict):
        h.update(np.ascontiguousarray(arr, dtype=np.int64).tobytes())
    h.update(repr([(d.victim, d.robot, d.step) for d in rec.detections]).encode())
    digest, certainty, health = GOLDEN[name]
    assert h.hexdigest()[:32] == digest
    assert rec.certainty[-1] == pytest.approx(certainty, rel=1e-12)
    assert rec.health_track.sum() == pytest.approx(health, rel=1e-12)


def reference_walk(pos, alive, obstacles, stay, rng):
    """The random walk as first written: one victim at a time, two draws each."""
    pos = np.array(pos, dtype=int)
    occupied = {tuple(p) for p in pos}
    for v in range(len(pos)):
        u, w = rng.random(2)
        if not alive[v] or u < stay:
            continue
        cand = [c for c in map(tuple, free_neighbours(pos[v], obstacles)) if c not in occupied]
        if not cand:
            continue
        new = cand[min(int(w * len(cand)), len(cand) - 1)]
        occupied.discard(tuple(pos[v]))
        occupied.add(new)
        pos[v] = new
    return pos


def crowded_walk(lx: int, ly: int, seed: int, n_vic: int) -> tuple:
    """A random ``lx`` x ``ly`` grid (a quarter obstacles) with up to ``n_vic`` victims on
    distinct free cells, about 80 % alive: ``(obstacles, positions, alive)``."""
    rng = np.random.default_rng(seed)
    obstacles = rng.random((lx, ly)) < 0.25
    free = np.flatnonzero(~obstacles.ravel())
    n_vic = min(n_vic, len(free))
    pos = np.column_stack(np.unravel_index(rng.choice(free, n_vic, replace=False), (lx, ly)))
    alive = rng.random(n_vic) < 0.8
    return obstacles, pos, alive


@settings(max_examples=60, deadline=None)
@given(st.integers(3, 9), st.integers(3, 9), st.integers(0, 10_000), st.floats(0, 1),
       st.integers(1, 30))
def test_walk_step_equals_the_one_victim_at_a_time_walk(lx, ly, seed, stay, n_vic):
    obstacles, pos, alive = crowded_walk(lx, ly, seed, n_vic)
    table = neighbour_table(obstacles)
    a, b, c = (np.random.default_rng(seed + 1) for _ in range(3))
    p_ref, p_one, p_tab = pos, pos, pos
    for _ in range(5):     # crowded grids: victims block each other, in victim order
        p_ref = reference_walk(p_ref, alive, obstacles, stay, a)
        p_one = walk_step(p_one, alive, obstacles, stay, b)
        p_tab = walk_step(p_tab, alive, obstacles, stay, c, table)
        assert (p_one == p_ref).all() and (p_tab == p_ref).all()
    assert a.random() == b.random() == c.random()     # the same number of draws


def test_neighbour_table_rows_are_the_free_neighbours():
    obstacles = np.zeros((5, 4), dtype=bool)
    obstacles[2, 1] = obstacles[4, 3] = True
    table = neighbour_table(obstacles)
    for x in range(5):
        for y in range(4):
            expect = [int(a) * 4 + int(b) for a, b in free_neighbours((x, y), obstacles)]
            assert [c for c in table[x * 4 + y] if c >= 0] == expect


def corner_scenario():
    return parse_scenario(small_scenario(
        obstacles={"cells": [[2, 1]]},
        robots=[{"start": [1, 1], "perception_radius": 3, "eta": 0.1},
                {"start": [0, 0], "perception_radius": 2, "eta": 0.5}]))


def test_step_rejects_illegal_cells_and_steps_legal_ones():
    sim = Simulation(corner_scenario())
    with pytest.raises(SimulationError, match=r"robot 0 jumps to \(3, 1\)"):
        sim.step([[3, 1], [0, 0]])
    with pytest.raises(SimulationError, match="obstacle"):
        sim.step([[2, 1], [0, 0]])
    with pytest.raises(SimulationError, match="off the grid"):
        sim.step([[1, 1], [-1, 0]])
    with pytest.raises(SimulationError, match="does not start"):
        sim.step_paths([np.array([[0, 0], [1, 1]]), np.array([[0, 0]])])
    assert sim.step_count == 0
    res = sim.step([[1, 2], [0, 0]])
    assert sim.step_count == 1 == res.step and sim.positions.tolist() == [[1, 2], [0, 0]]


def test_step_moves_turns_illegal_moves_into_stays():
    sim = Simulation(corner_scenario())
    legal = sim.legal_moves()
    for i, (x, y) in enumerate(sim.positions):          # brute force
        for j, (dx, dy) in enumerate(MOVES):
            nx, ny = x + dx, y + dy
            ok = 0 <= nx < 12 and 0 <= ny < 10 and not sim.obstacles[nx, ny]
            assert legal[i, j] == ok
    east = int(np.flatnonzero((MOVES == (1, 0)).all(axis=1))[0])
    south_west = int(np.flatnonzero((MOVES == (-1, -1)).all(axis=1))[0])
    _, illegal = sim.step_moves([east, south_west])       # into (2, 1): obstacle; off the grid
    assert illegal.tolist() == [True, True]
    assert sim.positions.tolist() == [[1, 1], [0, 0]]
    with pytest.raises(InputError):
        sim.step_moves([0, 9])
    with pytest.raises(InputError):
        sim.step_moves([0])


def test_view_step_reset_and_seed(small):
    sim = Simulation(small)
    assert sim.view().step == 1
    sim.step_moves([0, 0])
    assert sim.view().step == 2
    first = (sim.layout.obstacles.copy(), sim.victim_positions.copy())
    sim.reset(7)
    assert sim.step_count == 0 and sim.seed == 7
    other = Simulation(small, seed=7)
    assert (other.layout.obstacles == sim.layout.obstacles).all()
    sim.reset()
    assert (sim.layout.obstacles == first[0]).all() and sim.seed == small.seed


def test_global_victim_map_is_the_latest_record_over_robots(small):
    sim = Simulation(small)
    rec = simulate(small)
    for _ in range(small.steps):
        sim.step_paths(_paths_to(rec, sim))   # replay the run's moves
    view = sim.view()
    know = sim.knowledge
    for kv in view.global_victims:
        robots = np.flatnonzero(know.seen_step[:, kv.index] >= 0)
        last = know.seen_step[robots, kv.index].max()
        assert kv.seen_step == last
        r = robots[know.seen_step[robots, kv.index] == last][0]
        assert kv.position == tuple(know.seen_pos[r, kv.index]) and kv.health == know.seen_health[r, kv.index]
    assert (sim.positions == rec.positions[-1]).all()


def _paths_to(rec, sim):
    k = sim.step_count
    return [np.array([rec.positions[k, i], rec.positions[k + 1, i]]) for i in range(len(sim.positions))]
