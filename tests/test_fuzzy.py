"""The local fuzzy controller: Table 2, the membership configuration, fast path vs scikit-fuzzy."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydantic import ValidationError

from saropt.fuzzy.fast import priority, priority_map
from saropt.fuzzy.membership import (
    UNIVERSES,
    FuzzyConfig,
    default_config,
    memberships,
    trapezoid,
    universe,
)
from saropt.fuzzy.reference import reference_priorities, reference_priority
from saropt.fuzzy.rules import RULES, TERMS, rule_table

# Table 2 of the paper, rows copied from paper.tex (tab:fisrules).
PAPER_TABLE_2 = r"""
    	1 &    Low & Stable & Known & Very Low \\
        2 &    Low & Medium & Known & Very Low \\
        3 &    Low & Stable & Partial & Very Low \\
        4 &    Low & Medium & Partial & Low \\
        5 &    Low & Critical & Known & Low \\
        6 &    Medium & Medium & Partial & Low \\
        7 &    Medium & Critical & Known & Low \\
        8 &    Low & Stable & Unknown & Low \\
        9 &    Medium & Stable & Known & Medium \\
        10 &   Medium & Medium & Known & Medium \\
        11 &   Medium & Stable & Partial & Medium \\
        12 &   High & Stable & Partial & Medium \\
        13 &   High & Medium & Known & Medium \\
        14 &   High & Critical & Known & Medium \\
        15 &   Low & Critical & Partial & Medium \\
        16 &   Low & Medium & Unknown & Medium \\
        17 &   High & Stable & Known & High \\
        18 &   Medium & Stable & Unknown & High \\
        19 &   Medium & Medium & Unknown & High \\
        20 &   High & Stable & Unknown & High \\
        21 &   Low & Critical & Unknown & High \\
        22 &   Medium & Critical & Partial & Very High \\
        23 &   High & Medium & Partial & Very High \\
        24 &   Medium & Critical & Unknown & Very High \\
        25 &   High & Medium & Unknown & Very High \\
        26 &   High & Critical & Partial & Very High \\
        27 &   High & Critical & Unknown & Very High \\
"""

TOL = 1e-6  # fast path vs scikit-fuzzy, absolute, on the [0, 100] priority scale

# A value in the core (membership 1, all other terms 0) of every input term.
CORE = {
    "e_v": {"low": 0.0005, "medium": 0.0045, "high": 0.5},
    "h_v": {"critical": 10.0, "medium": 50.0, "stable": 90.0},
    "c": {"unknown": 0.1, "partial": 0.5, "known": 0.9},
}


def _paper_rows() -> list[tuple[int, str, str, str, str]]:
    rows = []
    for line in PAPER_TABLE_2.strip().splitlines():
        cells = [s.strip() for s in line.replace("\\\\", "").split("&")]
        number, e, h, c, rho = cells
        rows.append((int(number), *(s.lower().replace(" ", "_") for s in (e, h, c, rho))))
    return rows


def _term_centroid(config: FuzzyConfig, term: str) -> float:
    """Centroid of one unclipped output term, by scikit-fuzzy's own defuzzifier."""
    import skfuzzy

    x = universe(config, "rho")
    return float(skfuzzy.defuzz(x, trapezoid(x, config.rho[term]), "centroid"))


# ---------------------------------------------------------------- rules


def test_rules_match_paper_table_row_by_row():
    rows = _paper_rows()
    assert [r[0] for r in rows] == list(range(1, 28))
    assert len(RULES) == 27
    for (number, e, h, c, rho), rule in zip(rows, RULES):
        assert rule == (e, h, c, rho), f"rule R{number}"


def test_every_antecedent_appears_exactly_once():
    antecedents = [r[:3] for r in RULES]
    assert len(set(antecedents)) == 27
    assert set(antecedents) == set(itertools.product(TERMS["e_v"], TERMS["h_v"], TERMS["c"]))
    for e, h, c, rho in RULES:
        assert rho in TERMS["rho"]


def test_rule_table_dict():
    table = rule_table()
    assert len(table) == 27
    assert table[("low", "stable", "known")] == "very_low"
    assert table[("high", "critical", "unknown")] == "very_high"
    assert table[("medium", "medium", "partial")] == "low"
    assert all(table[r[:3]] == r[3] for r in RULES)


# ---------------------------------------------------------------- configuration


def test_default_config_shapes_and_universes():
    cfg = FuzzyConfig()
    for name in ("e_v", "h_v", "c", "rho"):
        assert tuple(cfg.terms(name)) == TERMS[name]
        lo, hi = UNIVERSES[name]
        x = universe(cfg, name)
        assert x[0] == lo and x[-1] == hi and np.all(np.diff(x) > 0)
        for abcd in cfg.terms(name).values():
            assert np.isin(abcd, x).all()  # corners are universe points
    assert UNIVERSES["rho"] == (0.0, 100.0)
    assert universe(cfg, "rho").size == cfg.rho_resolution == 201
    assert cfg.e_v_floor == 0.0005


def test_config_is_frozen_hashable_and_compared_by_value():
    a, b = FuzzyConfig(), FuzzyConfig(rho_resolution=201)
    assert a == b and hash(a) == hash(b)
    assert a != FuzzyConfig(rho_resolution=101)
    with pytest.raises(ValidationError):
        a.rho_resolution = 5
    assert FuzzyConfig.model_validate(a.model_dump()) == a


@pytest.mark.parametrize(
    "kwargs",
    [
        {"unknown_key": 1},
        {"e_v": {"low": [0, 0, 0.02, 0.1], "medium": [0.02, 0.1, 0.25, 0.5]}},  # missing term
        {
            "e_v": {
                "low": [0, 0, 0.02, 0.1],
                "medium": [0.02, 0.1, 0.25, 0.5],
                "high": [0.25, 0.5, 1, 1],
                "x": [0, 0, 1, 1],
            }
        },
        {
            "h_v": {
                "critical": [0, 0, 40, 20],
                "medium": [20, 40, 60, 80],
                "stable": [60, 80, 100, 100],
            }
        },  # c > d
        {
            "h_v": {
                "critical": [0, 30, 20, 40],
                "medium": [20, 40, 60, 80],
                "stable": [60, 80, 100, 100],
            }
        },  # b > c
        {
            "h_v": {
                "critical": [0, 0, 20, 40],
                "medium": [20, 40, 60, 80],
                "stable": [60, 80, 100, 120],
            }
        },  # outside
        {
            "c": {
                "unknown": [-0.1, 0, 0.2, 0.45],
                "partial": [0.2, 0.45, 0.55, 0.8],
                "known": [0.55, 0.8, 1, 1],
            }
        },
        {
            "c": {
                "unknown": [0, 0, 0.2, 0.3],
                "partial": [0.35, 0.45, 0.55, 0.8],
                "known": [0.55, 0.8, 1, 1],
            }
        },  # hole
        {
            "c": {
                "unknown": [0, 0, 0.2, 0.45],
                "partial": [0.45, 0.5, 0.55, 0.8],
                "known": [0.55, 0.8, 1, 1],
            }
        },  # hole at 0.45
        {
            "c": {
                "unknown": [0, 0, 0.2, 0.45],
                "partial": [0.2, 0.2, 0.55, 0.8],
                "known": [0.55, 0.8, 1, 1],
            }
        },  # vertical edge
        {
            "rho": {
                "very_low": [0, 0, 5, 20],
                "low": [5, 20, 30, 45],
                "medium": [30, 45, 55, 70],
                "high": [55, 70, 80, 95],
                "very_high": [80, 95, 100, "nan"],
            }
        },
        {
            "rho": {
                "very_low": [0, 0, 5, 20],
                "low": [5, 20, 30],
                "medium": [30, 45, 55, 70],
                "high": [55, 70, 80, 95],
                "very_high": [80, 95, 100, 100],
            }
        },  # three corners
        {"rho_resolution": 1},
        {"e_v_floor": -0.01},
        {"e_v_floor": 1.5},
    ],
)
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(ValidationError):
        FuzzyConfig(**kwargs)


def test_config_accepts_other_valid_trapezoids():
    cfg = FuzzyConfig(
        rho_resolution=57,
        c={
            "unknown": [0, 0, 0.1, 0.6],
            "partial": [0.05, 0.5, 0.5, 0.9],
            "known": [0.3, 0.95, 1, 1],
        },
    )
    assert cfg.c["partial"] == (0.05, 0.5, 0.5, 0.9)


def test_input_terms_cover_their_universes():
    cfg = default_config()
    for name in ("e_v", "h_v", "c"):
        lo, hi = UNIVERSES[name]
        x = np.union1d(np.linspace(lo, hi, 100_001), universe(cfg, name))
        best = memberships(cfg, name, x).max(axis=0)
        assert best.min() >= 0.5  # the defaults cross over at 0.5: never a weak spot
    # Every input triple thus fires the rule of its best terms (all 27 combinations are rules).
    rng = np.random.default_rng(3)
    e, h, c = rng.random(5000), 100 * rng.random(5000), rng.random(5000)
    strength = np.minimum.reduce(
        [memberships(cfg, n, v).max(axis=0) for n, v in (("e_v", e), ("h_v", h), ("c", c))]
    )
    assert strength.min() > 0


def test_e_v_terms_fit_the_sensor_model():
    cfg = default_config()
    mu = lambda v: dict(zip(TERMS["e_v"], memberships(cfg, "e_v", [v])[:, 0]))
    assert mu(cfg.e_v_floor) == {"low": 1.0, "medium": 0.0, "high": 0.0}
    at = lambda eta, r: mu((1 - eta) * np.exp(-r))
    for r in range(5):                     # 0.9 .. 0.0165: a victim within four cells is high
        assert at(0.1, r)["high"] == 1.0
    assert at(0.3, 4)["high"] > 0.7        # 0.0128
    assert at(0.1, 5)["medium"] > 0.95     # 0.0061
    assert 0.5 < at(0.1, 6)["medium"] < 0.7 and at(0.1, 6)["low"] > 0.3  # 0.0022


# ---------------------------------------------------------------- fast path vs scikit-fuzzy


def _corner_values(cfg: FuzzyConfig, name: str) -> np.ndarray:
    lo, hi = UNIVERSES[name]
    corners = {v for abcd in cfg.terms(name).values() for v in abcd}
    return np.array(sorted(corners | {lo, hi}), dtype=float)


def test_array_reference_equals_scalar_reference():
    rng = np.random.default_rng(11)
    e, h, c = rng.random(15), 100 * rng.random(15), rng.random(15)
    arr = reference_priorities(e, h, c)
    one = [reference_priority(*t) for t in zip(e, h, c)]
    assert_allclose(arr, one, atol=1e-12, rtol=0)


def test_fast_matches_reference_on_random_inputs():
    rng = np.random.default_rng(2024)
    n = 1500
    e = rng.random(n)
    e[: n // 3] = rng.random(n // 3) * 0.6  # the interesting part of e_v's universe
    h, c = 100 * rng.random(n), rng.random(n)
    err = np.abs(priority(e, h, c) - reference_priorities(e, h, c))
    assert err.max() < TOL


def test_fast_matches_reference_at_corners_and_bounds():
    cfg = default_config()
    e, h, c = (_corner_values(cfg, n) for n in ("e_v", "h_v", "c"))
    e = np.concatenate([e, [cfg.e_v_floor, -0.5, 1.5]])  # outside the universe: clipped
    h = np.concatenate([h, [30.0, -10.0, 130.0]])
    c = np.concatenate([c, [-1.0, 2.0]])
    ee, hh, cc = (a.ravel() for a in np.meshgrid(e, h, c, indexing="ij"))
    assert ee.size >= 500
    err = np.abs(priority(ee, hh, cc) - reference_priorities(ee, hh, cc))
    assert err.max() < TOL


def test_fast_matches_reference_on_memberships_hitting_universe_points():
    # memberships 0.5 / 0.25 put the clipping points of the output terms exactly on the
    # output universe; near-equal memberships put two clipping points into one segment.
    e = np.array([0.06, 0.04, 0.375, 0.3125, 0.06 + 1e-12, 0.06 - 1e-12])
    h = np.array([30.0, 25.0, 70.0, 75.0, 30.0 + 1e-9])
    c = np.array([0.325, 0.2625, 0.675, 0.7375, 0.325 - 1e-12])
    ee, hh, cc = (a.ravel() for a in np.meshgrid(e, h, c, indexing="ij"))
    err = np.abs(priority(ee, hh, cc) - reference_priorities(ee, hh, cc))
    assert err.max() < TOL


def test_fast_matches_reference_for_another_config():
    cfg = FuzzyConfig(
        rho_resolution=57,  # corners off the evenly spaced points, asymmetric, a triangle
        rho={
            "very_low": [0, 0, 3.3, 17.1],
            "low": [4.2, 21, 31, 44.4],
            "medium": [33, 47.7, 47.7, 66],
            "high": [50, 71, 79, 97],
            "very_high": [81, 96.5, 100, 100],
        },
        c={
            "unknown": [0, 0, 0.1, 0.6],
            "partial": [0.05, 0.5, 0.5, 0.9],
            "known": [0.3, 0.95, 1, 1],
        },
    )
    rng = np.random.default_rng(7)
    n = 600
    e, h, c = rng.random(n), 100 * rng.random(n), rng.random(n)
    err = np.abs(priority(e, h, c, cfg) - reference_priorities(e, h, c, cfg))
    assert err.max() < TOL
    assert np.abs(priority(e, h, c, cfg) - priority(e, h, c)).max() > 1.0  # the config is used


def _random_terms(rng: np.random.Generator, name: str) -> dict[str, list[float]]:
    """Random valid trapezoids (shoulders at the bounds, arbitrary overlaps, off-grid corners)."""
    lo, hi = UNIVERSES[name]
    n = len(TERMS[name])
    while True:
        terms = {}
        for i, term in enumerate(TERMS[name]):
            pts = np.sort(rng.uniform(lo, hi, 4))
            if i == 0:
                pts[:2] = lo
            if i == n - 1:
                pts[2:] = hi
            terms[term] = np.sort(pts).tolist()
        try:
            FuzzyConfig(**{name: terms})
        except ValidationError:
            continue
        return terms


def test_fast_matches_reference_for_random_configs():
    rng = np.random.default_rng(123)
    for _ in range(6):
        kwargs = {name: _random_terms(rng, name) for name in ("e_v", "h_v", "c", "rho")}
        cfg = FuzzyConfig(**kwargs, rho_resolution=int(rng.choice([11, 57, 101, 333])))
        n = 80
        e, h, c = rng.random(n), 100 * rng.random(n), rng.random(n)
        e[:8] = rng.choice(np.ravel(list(kwargs["e_v"].values())), 8)  # at corners
        h[8:16] = rng.choice(np.ravel(list(kwargs["h_v"].values())), 8)
        c[16:24] = rng.choice(np.ravel(list(kwargs["c"].values())), 8)
        err = np.abs(priority(e, h, c, cfg) - reference_priorities(e, h, c, cfg))
        assert err.max() < TOL


def test_fast_path_shapes_and_broadcasting():
    p = priority(0.01, 100.0, 1.0)
    assert isinstance(p, np.ndarray) and p.shape == ()
    e = np.linspace(0, 1, 12).reshape(3, 4)
    out = priority(e, np.array([[10.0], [50.0], [90.0]]), 0.3)
    assert out.shape == (3, 4)
    assert_allclose(out[1], priority(e[1], 50.0, 0.3))
    assert priority(np.zeros((0, 3)), 1.0, 0.5).shape == (0, 3)
    assert np.isnan(priority(np.nan, 50.0, 0.5))
    big = np.random.default_rng(0).random(5000)  # more than one block
    assert_allclose(
        priority(big, 40.0, big),
        np.concatenate([priority(big[:10], 40.0, big[:10]), priority(big[10:], 40.0, big[10:])]),
    )


# ---------------------------------------------------------------- behaviour that follows from Table 2


def test_term_cores_give_the_centroid_of_the_rule_consequent():
    cfg = default_config()
    centroid = {t: _term_centroid(cfg, t) for t in TERMS["rho"]}
    assert all(a < b for a, b in zip(list(centroid.values()), list(centroid.values())[1:]))
    e = [CORE["e_v"][r[0]] for r in RULES]
    h = [CORE["h_v"][r[1]] for r in RULES]
    c = [CORE["c"][r[2]] for r in RULES]
    assert_allclose(priority(e, h, c), [centroid[r[3]] for r in RULES], atol=1e-9)
    # The floor, a stable victim-free cell: known -> very low, never scanned -> low.
    assert_allclose(
        priority(cfg.e_v_floor, 100.0, [1.0, 0.0]), [centroid["very_low"], centroid["low"]]
    )


def _sweeps():
    """Sweeps of one input over its universe with the other two in term cores, and the
    consequents Table 2 assigns to the swept variable's terms, low to high."""
    rank = {t: i for i, t in enumerate(TERMS["rho"])}
    table = rule_table()
    names = ("e_v", "h_v", "c")
    for v in names:
        others = [n for n in names if n != v]
        for t1, t2 in itertools.product(TERMS[others[0]], TERMS[others[1]]):
            seq = []
            for tv in TERMS[v]:
                key = {others[0]: t1, others[1]: t2, v: tv}
                seq.append(table[(key["e_v"], key["h_v"], key["c"])])
            fixed = {others[0]: CORE[others[0]][t1], others[1]: CORE[others[1]][t2]}
            yield v, fixed, [rank[s] for s in seq], seq


def _sweep(v, fixed):
    lo, hi = UNIVERSES[v]
    x = np.linspace(lo, hi, 3001)
    args = {**fixed, v: x}
    return priority(args["e_v"], args["h_v"], args["c"])


def test_priority_is_monotone_where_the_table_is():
    """Along a sweep whose consequents are monotone in Table 2 the priority is monotone,
    unless two adjacent terms share a shoulder consequent (see the next test)."""
    checked = 0
    for v, fixed, ranks, seq in _sweeps():
        up = all(a <= b for a, b in itertools.pairwise(ranks))
        down = all(a >= b for a, b in itertools.pairwise(ranks))
        shared_shoulder = any(
            a == b and a in ("very_low", "very_high") for a, b in itertools.pairwise(seq)
        )
        if not (up or down) or shared_shoulder:
            continue
        d = np.diff(_sweep(v, fixed))
        if up:
            assert d.min() >= -1e-9, (v, fixed, seq)
        else:
            assert d.max() <= 1e-9, (v, fixed, seq)
        checked += 1
    assert checked == 15
    # e.g. lower certainty never lowers the priority of a low-probability, critical cell:
    assert np.all(np.diff(_sweep("c", {"e_v": 0.0005, "h_v": 10.0})) <= 1e-9)


def test_shared_shoulder_consequent_bends_monotonicity_only_slightly():
    """Where two adjacent input terms both lead to very_low (or very_high), max aggregation
    clips that shoulder term to 0.5 in their overlap, which moves its centroid by ~1.27:
    e.g. a victim-free stable cell scores 7.0 when partially or fully known and 8.27 at
    c = 0.675.  Bounded, but not monotone."""
    worst = 0.0
    for v, fixed, ranks, seq in _sweeps():
        if not any(a == b and a in ("very_low", "very_high") for a, b in itertools.pairwise(seq)):
            continue
        p = _sweep(v, fixed)
        up = all(a <= b for a, b in itertools.pairwise(ranks))
        down = all(a >= b for a, b in itertools.pairwise(ranks))
        if up:
            worst = max(worst, float((np.maximum.accumulate(p) - p).max()))
        elif down:
            worst = max(worst, float((p - np.minimum.accumulate(p)).max()))
    assert 1.0 < worst < 1.5
    no_victim = priority(0.0005, 100.0, np.array([0.5, 0.675, 0.9]))
    assert no_victim[1] > no_victim[0] == pytest.approx(no_victim[2])


def test_priority_stays_inside_the_output_universe():
    rng = np.random.default_rng(5)
    p = priority(rng.random(20000), 100 * rng.random(20000), rng.random(20000))
    cfg = default_config()
    assert np.all(p >= _term_centroid(cfg, "very_low") - 1e-9)
    assert np.all(p <= _term_centroid(cfg, "very_high") + 1e-9)


# ---------------------------------------------------------------- priority map


def test_priority_map_zeroes_obstacles():
    rng = np.random.default_rng(9)
    shape = (7, 5)
    e, h, c = rng.random(shape), 100 * rng.random(shape), rng.random(shape)
    obstacles = rng.random(shape) < 0.3
    obstacles[0, 0], obstacles[0, 1] = True, False
    rho = priority_map(e, h, c, obstacles=obstacles)
    assert rho.shape == shape
    assert np.all(rho[obstacles] == 0.0)
    assert_allclose(rho[~obstacles], priority(e, h, c)[~obstacles])
    assert np.all(rho[~obstacles] > 0.0)
    assert_allclose(priority_map(e, h, c), priority(e, h, c))
