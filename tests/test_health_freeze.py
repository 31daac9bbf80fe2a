"""A victim's health freezes at its first detection (the default), and the other reading.

Checked on scenarios generated here (random grids, robots, victims), from the
victims.csv a run writes: before its first detection a victim's health follows
eq. (5)-(6) from its initial value, from that step on it is constant; with
``victims.health_freezes_on_detection: false`` it follows eq. (5)-(6) throughout.
Then the paper's case 5: Table 6's health values follow from the initial health
only if the health freezes, and the case-5 file under the paper profile gives
Table 6's value wherever the detection step is the paper's.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from saropt.api import run_scenario
from saropt.world.scenario import parse_scenario, read_yaml
from saropt.studies.cases import PAPER_TABLE6
from saropt.world.victims import health_step

REPO = Path(__file__).resolve().parents[1]
ALPHA, BETA, GAMMA, CRIT = 0.25, 1.0 / 60.0, 1.0, 30.0


def generated(seed: int, freeze: bool | None = None, controller: str = "selfish") -> dict:
    """A random scenario: grid, obstacles, robots and victims drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    w, h = (int(v) for v in rng.integers(9, 15, size=2))
    cells = rng.choice(w * h, size=2, replace=False)
    robots = [{"start": [int(c % w), int(c // w)], "perception_radius": float(rng.choice([2.5, 3, 4])),
               "eta": float(rng.choice([0.1, 0.3, 0.5]))} for c in cells]
    victims = {"random_count": int(rng.integers(5, 9)), "random_health": [3.0, 60.0],
               "stay_probability": float(rng.choice([0.6, 0.9]))}
    if freeze is not None:
        victims["health_freezes_on_detection"] = freeze
    return {"name": f"gen{seed}", "seed": seed, "steps": 45, "grid": {"width": w, "height": h},
            "obstacles": {"random_count": int(rng.integers(0, 8))},
            "initial_certainty": {"default": float(rng.uniform(0, 0.5))}, "victims": victims,
            "robots": robots, "controller": controller, "solver": "local",
            "supervisor": {"tau_int": 5, "horizon": 3, "budget": "small"}}


def model(h0: float, steps: int) -> np.ndarray:
    """Eq. (5)-(6) iterated from ``h0``: the health at steps 0..steps."""
    out = [float(h0)]
    for _ in range(steps):
        out.append(float(health_step(np.array([out[-1]]), ALPHA, BETA, GAMMA, CRIT)[0]))
    return np.array(out)


def victims_csv(folder: Path) -> np.ndarray:
    """Health ``(T+1, V)`` from a run's victims.csv."""
    with open(folder / "victims.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    steps = max(int(r["step"]) for r in rows) + 1
    n = max(int(r["victim"]) for r in rows) + 1
    health = np.full((steps, n), np.nan)
    for r in rows:
        health[int(r["step"]), int(r["victim"])] = float(r["health"])
    return health


def first_detection(metrics: dict) -> dict[int, int]:
    out: dict[int, int] = {}
    for d in metrics["detections"]:
        out[d["victim"]] = min(out.get(d["victim"], d["step"]), d["step"])
    return out


@pytest.mark.parametrize("seed", [101, 202, 303, 404])
def test_health_is_constant_from_detection_and_follows_the_model_before(tmp_path, seed):
    _, m = run_scenario(parse_scenario(generated(seed)), tmp_path, plots=False)
    health = victims_csv(tmp_path)
    first = first_detection(m)
    assert first, "no victim detected: the test would prove nothing"
    for v in range(health.shape[1]):
        expected = model(health[0, v], health.shape[0] - 1)
        k = first.get(v)
        if k is None:
            np.testing.assert_allclose(health[:, v], expected, atol=1e-9)
            continue
        np.testing.assert_allclose(health[:k + 1, v], expected[:k + 1], atol=1e-9)
        assert np.all(health[k:, v] == health[k, v]), f"victim {v} changed after step {k}"
        det = [d for d in m["detections"] if d["victim"] == v and d["step"] == k]
        assert det[0]["health"] == pytest.approx(health[k, v])
    # the counts agree with the track: found alive never die, deaths are deaths before found
    assert m["victims_found_alive"] + m["victims_found_dead"] == m["victims_found"]
    assert m["victims_deceased_before_found"] == m["victims_deceased"] == int((health[-1] <= 0).sum())
    alive = sum(health[k, v] > 0 for v, k in first.items())
    assert m["victims_found_alive"] == alive


@pytest.mark.parametrize("seed", [101, 303])
def test_without_the_freeze_health_follows_the_model_throughout(tmp_path, seed):
    _, m = run_scenario(parse_scenario(generated(seed, freeze=False)), tmp_path, plots=False)
    health = victims_csv(tmp_path)
    assert first_detection(m)
    for v in range(health.shape[1]):
        np.testing.assert_allclose(health[:, v], model(health[0, v], health.shape[0] - 1), atol=1e-9)
    died_unfound = sum((health[:, v] <= 0).any() for v in range(health.shape[1])
                       if v not in first_detection(m))
    assert m["victims_deceased_before_found"] == m["victims_found_dead"] + died_unfound


def test_freezing_saves_victims_found_alive(tmp_path):
    """Same world and walk, both readings: a victim found alive only dies without the freeze."""
    seed = 202
    _, on = run_scenario(parse_scenario(generated(seed)), tmp_path / "on", plots=False)
    _, off = run_scenario(parse_scenario(generated(seed, freeze=False)), tmp_path / "off", plots=False)
    assert on["victims_deceased"] <= off["victims_deceased"]
    assert off["victims_deceased"] == int((victims_csv(tmp_path / "off")[-1] <= 0).sum())


# --- case 5 and Table 6 -----------------------------------------------------------------------


CASE5_H0 = {"v1": 30.0, "v2": 30.0, "v3": 20.0, "v4": 15.0, "v5": 30.0, "v6": 30.0}


def test_table6_follows_from_the_initial_health_only_with_the_freeze():
    """Every Table 6 value is h(k) at the detection step k (or at 35, undetected)."""
    for ctrl, table in PAPER_TABLE6.items():
        for v, (paper, _, k) in table.items():
            h = model(CASE5_H0[v], 35)
            frozen = h[k] if k is not None else h[35]
            assert frozen == pytest.approx(paper, abs=0.006), (ctrl, v)
    # without the freeze a detected victim would have kept falling to h(35)
    moved = [v for t in PAPER_TABLE6.values() for v, (p, _, k) in t.items()
             if k is not None and abs(model(CASE5_H0[v], 35)[35] - p) > 0.5]
    assert len(moved) == 7


@pytest.mark.slow
def test_case5_paper_profile_reproduces_table6_where_the_story_matches(tmp_path):
    data = dict(read_yaml(REPO / "studies" / "cases" / "scenarios" / "case5.yaml"),
                profile="paper", steps=35)
    compared = 0
    for ctrl in ("selfish", "cooperative"):
        out = tmp_path / ctrl
        _, m = run_scenario(parse_scenario(dict(data, controller=ctrl)), out, plots=False)
        health = victims_csv(out)
        first = first_detection(m)
        for v, (paper, _, k) in PAPER_TABLE6[ctrl].items():
            idx = int(v[1:]) - 1
            assert health[0, idx] == CASE5_H0[v]
            if first.get(idx) == k:  # the story matches: same detection step, or both undetected
                assert health[-1, idx] == pytest.approx(paper, abs=0.006), (ctrl, v, k)
                compared += 1
    # at this code 4 selfish entries follow the story (v1, v3, v4, v6); 3 keeps the check meaningful
    assert compared >= 3, "too few victims follow the paper's story to check Table 6"
