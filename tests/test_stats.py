"""The report's statistics: Holm's correction (hand-computed values), paired tests, the verdict rule."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InternalError
from scipy import stats as sps

from saropt.studies.stats import (
    MIN_PAIRS,
    Comparison,
    adjust,
    claim_verdict,
    compare,
    comparison_verdict,
    detectable,
    holm,
    proportion,
    story_verdict,
    tost,
)


def with_holm(parts):
    return adjust(parts)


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


def _cmp(diff, expect, p_adj, margin=None, ci=None, paper=None):
    ci = ci if ci is not None else (diff - 0.1, diff + 0.1)
    return Comparison("x", 20, 1.0, 1.0, diff, ci, p_adj, expect, margin, paper, p_adj=p_adj)


@pytest.mark.parametrize("diff, expect, p, verdict", [
    (+1.0, +1, 0.01, "agrees"),
    (-1.0, -1, 0.01, "agrees"),
    (-1.0, +1, 0.01, "disagrees"),      # significant the other way
    (+1.0, -1, 0.001, "disagrees"),
    (+1.0, +1, 0.2, "inconclusive"),    # the paper's direction, not significant
    (-1.0, +1, 0.2, "inconclusive"),    # reversed, not significant
    (+1.0, +1, 0.05, "inconclusive"),   # p must be below 0.05
])
def test_directional_verdicts(diff, expect, p, verdict):
    assert comparison_verdict(_cmp(diff, expect, p)) == verdict


def test_verdicts_use_the_papers_effect():
    # significant, the paper's effect inside [0.9, 1.1]: agrees; outside: direction only
    assert comparison_verdict(_cmp(1.0, +1, 0.01, paper=1.05)) == "agrees"
    assert comparison_verdict(_cmp(1.0, +1, 0.01, paper=3.0)) == "agrees in direction only"
    # ... unless within the paper's margin of the interval
    assert comparison_verdict(_cmp(1.0, +1, 0.01, paper=1.5, margin=0.5)) == "agrees"
    # not significant, interval [-1, 3] holds 0 and the paper's 2: inconclusive
    assert comparison_verdict(_cmp(1.0, +1, 0.3, ci=(-1.0, 3.0), paper=2.0)) == "inconclusive"
    # not significant, the interval excludes the paper's -30: the paper's effect is excluded
    assert comparison_verdict(_cmp(2.0, -1, 0.9, ci=(-6.0, 14.0), paper=-30.0)) == "disagrees"


def test_comparability_is_an_equivalence_test():
    inside = _cmp(0.1, 0, 0.01, margin=1.0, ci=(-0.4, 0.6))
    assert comparison_verdict(inside) == "agrees"
    wide = _cmp(0.1, 0, 0.3, margin=1.0, ci=(-1.5, 1.7))
    assert comparison_verdict(wide) == "inconclusive"
    far = _cmp(3.0, 0, 1.0, margin=1.0, ci=(2.5, 3.5))
    assert comparison_verdict(far) == "disagrees"
    with pytest.raises(InternalError):
        compare("x", {1: 1.0}, {1: 1.0}, 0)


def test_tost_is_the_larger_of_two_one_sided_wilcoxon_tests():
    d = np.array([0.3, -0.2, 0.1, 0.4, -0.1, 0.2, 0.05, -0.3, 0.15, 0.25])
    lo = sps.wilcoxon(d + 1.0, alternative="greater").pvalue
    hi = sps.wilcoxon(d - 1.0, alternative="less").pvalue
    assert tost(d, 1.0) == pytest.approx(max(lo, hi))
    # all ten shifted differences positive: the exact one-sided p is 1 / 2**10
    assert lo == pytest.approx(1 / 1024)
    c = compare("x", _seeds(d), _seeds(np.zeros(10)), 0, margin=1.0)
    assert c.p == pytest.approx(max(lo, hi))


def test_detectable_effect_has_80_percent_power():
    d = np.random.default_rng(5).normal(0.0, 2.0, 20)
    mde = detectable(d)
    n, sd = len(d), d.std(ddof=1)
    crit = sps.t.ppf(0.975, n - 1)
    nc = mde * np.sqrt(n) / sd
    power = sps.nct.sf(crit, n - 1, nc) + sps.nct.cdf(-crit, n - 1, nc)
    assert power == pytest.approx(0.8, abs=1e-6)
    # close to the normal approximation (z_0.975 + z_0.8) sd / sqrt(n), a little larger
    assert 1.0 < mde / ((1.959964 + 0.841621) * sd / np.sqrt(n)) < 1.1


def test_wilson_interval_and_story_verdict():
    p = proportion(0, 20)
    # Wilson for 0/20: upper bound z^2 / (n + z^2) = 3.8415 / 23.8415
    assert p.lo == pytest.approx(0.0, abs=1e-12) and p.hi == pytest.approx(3.8415 / 23.8415, rel=1e-4)
    assert story_verdict(p, True) == "disagrees" and story_verdict(p, False) == "agrees"
    assert story_verdict(proportion(10, 20), True) == "inconclusive"
    assert story_verdict(proportion(19, 20), True) == "agrees"
    assert story_verdict(proportion(1, 1), True) == "not tested"  # one run counts nothing
    assert story_verdict(proportion(5, 20), None) == "not tested"


def test_claim_verdict_from_its_parts():
    agree, rev = _cmp(1.0, +1, 0.01), _cmp(-1.0, +1, 0.01)
    weak = _cmp(1.0, +1, 0.5)
    direction = _cmp(1.0, +1, 0.01, paper=5.0)
    untested = compare("x", {1: 1.0}, {1: 0.0}, +1)
    assert claim_verdict([agree, agree]) == "agrees"
    assert claim_verdict([agree, untested]) == "agrees"       # untested parts do not count
    assert claim_verdict([agree, direction]) == "agrees in direction only"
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


def test_holm_runs_within_each_family():
    a = _seeds(np.arange(1.0, 13.0))
    b = _seeds(np.zeros(12))
    parts = [compare(f"x{k}", a, b, +1, family="f1" if k < 3 else "f2") for k in range(4)]
    fixed = adjust(parts)
    assert all(f.p_adj == pytest.approx(min(1.0, 3 * parts[0].p)) for f in fixed[:3])
    assert fixed[3].p_adj == pytest.approx(parts[3].p)


def test_log_ratio_is_the_geometric_mean_ratio():
    a = _seeds([1.0, 2.0, 4.0, 1.0, 2.0, 4.0])
    b = _seeds([2.0, 4.0, 8.0, 2.0, 4.0, 8.0])
    c = compare("t", a, b, -1, kind="log_ratio", paper=np.log(0.5))
    assert np.exp(c.diff) == pytest.approx(0.5) and c.text().startswith("ratio x0.5")
