"""The report's statistics: Holm's correction (hand-computed values), paired tests, the verdict rule."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.studies.stats import (
    MIN_PAIRS,
    Comparison,
    claim_verdict,
    compare,
    comparison_verdict,
    holm,
    with_holm,
)


def test_holm_against_hand_computed_values():
    # sorted: 0.005 * 4 = 0.02, 0.01 * 3 = 0.03, 0.03 * 2 = 0.06, 0.04 * 1 = 0.04 -> max(0.06, 0.04)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    # monotone: 0.2 * 3 = 0.6, 0.2 * 2 = 0.4 -> 0.6, 0.5 * 1 = 0.5 -> 0.6
    assert holm([0.5, 0.2, 0.2]) == pytest.approx([0.6, 0.6, 0.6])
    # capped at 1: 0.6 * 2 = 1.2 -> 1, 0.7 -> max(1, 0.7)
    assert holm([0.7, 0.6]) == pytest.approx([1.0, 1.0])
    # NaN (not tested) is left out of m and stays NaN: m = 2
    out = holm([0.01, float("nan"), 0.04])
    assert out[0] == pytest.approx(0.02) and np.isnan(out[1]) and out[2] == pytest.approx(0.04)
    assert holm([]).size == 0 and np.isnan(holm([float("nan")])).all()


def test_holm_never_lowers_a_p_value_and_bonferroni_bounds_it():
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 0.2, 25)
    q = holm(p)
    assert np.all(q >= p - 1e-15)
    assert np.all(q <= np.minimum(1.0, len(p) * p) + 1e-15)
    order = np.argsort(p)
    assert np.all(np.diff(q[order]) >= -1e-15)  # step-down: monotone in p


def _seeds(values) -> dict[int, float]:
    return {s: float(v) for s, v in enumerate(values, start=1)}


def test_wilcoxon_p_of_six_positive_differences_is_the_exact_value():
    # all six differences positive: the exact two-sided p is 2 / 2**6
    c = compare("x", _seeds([2, 3, 4, 5, 6, 7]), _seeds([1, 1, 1, 1, 1, 1]), +1)
    assert c.n == 6 and c.p == pytest.approx(2 / 64)
    assert c.diff == pytest.approx(np.mean([1, 2, 3, 4, 5, 6]))
    assert c.ci[0] <= c.diff <= c.ci[1] and c.ci[0] > 0


def test_too_few_seeds_is_not_tested():
    c = with_holm([compare("x", _seeds(range(MIN_PAIRS - 1)), 0.0, +1)])[0]
    assert not c.tested and "needs" in c.reason
    assert comparison_verdict(c) == "not tested" and claim_verdict([c]) == "not tested"
    one = compare("x", {1: 3.0}, {1: 1.0}, +1)
    assert claim_verdict(with_holm([one])) == "not tested" and np.isnan(one.p)


def test_a_stated_reason_overrides_the_data():
    c = compare("x", _seeds(range(10, 30)), _seeds(range(20)), +1, reason="runs of 20 steps")
    assert c.reason == "runs of 20 steps" and comparison_verdict(with_holm([c])[0]) == "not tested"


def test_identical_values_give_p_one_and_a_point_interval():
    a = _seeds(np.arange(12.0))
    c = compare("x", a, a, +1)
    assert c.p == 1.0 and c.ci == (0.0, 0.0) and c.diff == 0.0


def _cmp(diff, expect, p_holm, delta=None, ci=None):
    ci = ci if ci is not None else (diff - 0.1, diff + 0.1)
    return Comparison("x", 20, 1.0, 1.0, diff, ci, p_holm, expect, delta, p_holm=p_holm)


@pytest.mark.parametrize("diff, expect, p, verdict", [
    (+1.0, +1, 0.01, "agrees"),
    (-1.0, -1, 0.01, "agrees"),
    (-1.0, +1, 0.01, "disagrees"),      # the main part reversed and significant
    (+1.0, -1, 0.001, "disagrees"),
    (+1.0, +1, 0.2, "inconclusive"),    # the paper's direction, not significant
    (-1.0, +1, 0.2, "inconclusive"),    # reversed, not significant
    (+1.0, +1, 0.05, "inconclusive"),   # p must be below 0.05
])
def test_directional_verdicts(diff, expect, p, verdict):
    assert comparison_verdict(_cmp(diff, expect, p)) == verdict


def test_comparability_verdicts():
    inside = _cmp(0.1, 0, 0.3, delta=1.0, ci=(-0.4, 0.6))
    assert comparison_verdict(inside) == "agrees"
    wide = _cmp(0.1, 0, 0.3, delta=1.0, ci=(-1.5, 1.7))
    assert comparison_verdict(wide) == "inconclusive"
    far = _cmp(3.0, 0, 0.001, delta=1.0, ci=(2.5, 3.5))
    assert comparison_verdict(far) == "disagrees"
    small = _cmp(0.5, 0, 0.001, delta=1.0, ci=(0.2, 1.3))  # significant but within the margin
    assert comparison_verdict(small) == "inconclusive"
    with pytest.raises(ValueError):
        compare("x", {1: 1.0}, {1: 1.0}, 0)


def test_claim_verdict_from_its_parts():
    agree, rev = _cmp(1.0, +1, 0.01), _cmp(-1.0, +1, 0.01)
    weak = _cmp(1.0, +1, 0.5)
    untested = compare("x", {1: 1.0}, {1: 0.0}, +1)
    assert claim_verdict([agree, agree]) == "agrees"
    assert claim_verdict([agree, untested]) == "agrees"       # untested parts do not count
    assert claim_verdict([agree, weak]) == "partly"
    assert claim_verdict([agree, rev]) == "partly"
    assert claim_verdict([rev, agree]) == "disagrees"        # a reversed main part
    assert claim_verdict([weak, agree]) == "inconclusive"
    assert claim_verdict([untested, agree]) == "not tested"
    assert claim_verdict([]) == "not tested"


def test_variance_comparison_is_paired_and_reproducible():
    rng = np.random.default_rng(7)
    low = _seeds(10 + 0.1 * rng.normal(size=20))
    high = _seeds(10 + 3.0 * rng.normal(size=20))
    c = compare("var", low, high, -1, kind="variance")
    assert c.diff < 0 and c.ci[1] < 0 and c.p < 0.05
    assert compare("var", high, low, -1, kind="variance").diff == pytest.approx(-c.diff)
    again = compare("var", low, high, -1, kind="variance")
    assert (again.ci, again.p) == (c.ci, c.p)  # fixed resampling seed
    assert comparison_verdict(with_holm([c])[0]) == "agrees"


def test_holm_is_applied_across_all_comparisons():
    a = _seeds(np.arange(1.0, 13.0))
    b = _seeds(np.zeros(12))
    parts = [compare(f"x{k}", a, b, +1) for k in range(4)]
    fixed = with_holm(parts)
    assert all(f.p_holm == pytest.approx(min(1.0, 4 * parts[0].p)) for f in fixed)
