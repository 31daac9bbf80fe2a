"""Paired statistics of the report: per-seed comparisons, Holm's correction, the verdict rule.

Two controllers run on the same seed see the same world (the seed places the
obstacles and victims and drives the victims' walk), so they are compared seed by
seed.  For per-seed values ``a_s`` and ``b_s`` (``b`` may be a constant, e.g. a
level of 80 %):

- the *difference* is ``mean_s (a_s - b_s)``, with a 95 % bootstrap confidence
  interval (:func:`scipy.stats.bootstrap`, BCa, 9999 resamples, a fixed seed;
  the percentile method where BCa is undefined);
- its p-value is the two-sided Wilcoxon signed-rank test of the differences
  (:func:`scipy.stats.wilcoxon`; zero differences are dropped; the exact
  distribution without ties, the normal approximation with the tie correction
  where absolute differences tie; all differences zero gives p = 1);
- for a claim about spread (the variance of a metric across seeds) the statistic
  is ``var(a) - var(b)`` (ddof 1), the interval a paired bootstrap, the p-value a
  paired permutation test (:func:`scipy.stats.permutation_test`, the two values of
  a seed swapped at random, 9999 resamples, a fixed seed).

Every p-value of a report is then corrected for the number of tests with Holm's
step-down method (:func:`holm`).  A comparison needs at least :data:`MIN_PAIRS`
seeds: with fewer, no two-sided Wilcoxon test can reach p < 0.05
(its smallest p-value is ``2 / 2**n``), and the comparison is *not tested*.

The verdict of one comparison (:func:`comparison_verdict`), against the paper's
expectation ``expect``:

- ``+1`` / ``-1`` (the paper says ``a > b`` / ``a < b``): ``agrees`` if the Holm
  p-value is below :data:`ALPHA` and the difference has the paper's sign,
  ``disagrees`` if it is below and the sign is reversed, else ``inconclusive``;
- ``0`` (the paper says "comparable", within a stated margin ``delta``):
  ``agrees`` if the confidence interval lies inside ``[-delta, delta]``,
  ``disagrees`` if the Holm p-value is below ALPHA and ``|difference| > delta``,
  else ``inconclusive``.

A claim's verdict (:func:`claim_verdict`) follows from its parts, the first being
its main part: ``not tested`` if the main part is; ``disagrees`` if the main part
disagrees; ``agrees`` if every tested part agrees; ``partly`` if the main part
agrees and another does not; else ``inconclusive``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import stats

__all__ = [
    "ALPHA",
    "MIN_PAIRS",
    "RULE",
    "VERDICTS",
    "Comparison",
    "claim_verdict",
    "compare",
    "holm",
    "mean_ci",
    "paired_arrays",
    "comparison_verdict",
    "with_holm",
]

ALPHA = 0.05
"""Significance level, applied to Holm-corrected p-values."""

MIN_PAIRS = 6
"""Fewest paired seeds for a test: 2 / 2**6 = 0.031 is the first Wilcoxon p-value below 0.05."""

N_RESAMPLES = 9999
SEED = 20240521
"""Seed of the bootstrap and permutation resampling (results are reproducible)."""

VERDICTS = ("agrees", "partly", "inconclusive", "disagrees", "not tested")

RULE = (
    "**How the verdicts are given (one rule for every claim).** Runs are compared seed by seed "
    "(both controllers see the same world). Each comparison gives the mean paired difference "
    "with a 95 % bootstrap confidence interval (BCa, 9999 resamples, fixed seed) and a two-sided "
    "Wilcoxon signed-rank p-value (for a claim about spread: the difference of the variances, a "
    "paired bootstrap interval and a paired permutation test); all p-values of this report are "
    "Holm-corrected together. A comparison *agrees* when the corrected p-value is below 0.05 and "
    "the difference goes the paper's way, *disagrees* when it is below 0.05 and goes the other "
    "way, and is *inconclusive* otherwise; a claim that two things are comparable agrees when the "
    "confidence interval lies inside the stated margin and disagrees when the difference is "
    "significant and larger than the margin. A claim's first comparison is its main part: the "
    "claim *disagrees* when its main part does, *agrees* when every part does, is *partly* right "
    "when the main part agrees and another part does not, and *inconclusive* otherwise. With "
    f"fewer than {MIN_PAIRS} seeds (no Wilcoxon test can then reach p < 0.05), or runs shorter "
    "than the paper's, a claim is *not tested* and gets no verdict. How close a measured number "
    "is to the paper's is shown beside it but does not enter the verdict."
)
"""The rule, as the report states it at the top."""


@dataclass(frozen=True)
class Comparison:
    """One paired comparison: ``a`` against ``b`` over seeds, with the paper's expectation.

    ``expect`` is +1 (the paper says a > b), -1 (a < b) or 0 (comparable within
    ``delta``).  ``diff`` is mean(a - b) (or var(a) - var(b) for ``kind="variance"``),
    ``ci`` its 95 % interval, ``p`` the raw p-value and ``p_holm`` the corrected one
    (NaN until :func:`with_holm`).  ``reason`` says why it was not tested.
    """

    label: str
    n: int
    mean_a: float
    mean_b: float
    diff: float
    ci: tuple[float, float]
    p: float
    expect: int
    delta: float | None = None
    kind: str = "mean"
    p_holm: float = float("nan")
    reason: str = ""

    @property
    def tested(self) -> bool:
        return not self.reason

    def text(self, fmt: str = ".3g") -> str:
        """``diff [lo, hi], p = .. (Holm ..), n = ..`` or why it was not tested."""
        if not self.tested:
            return f"not tested ({self.reason})"
        what = "var diff" if self.kind == "variance" else "diff"
        return (f"{what} {self.diff:+{fmt}} [{self.ci[0]:+{fmt}}, {self.ci[1]:+{fmt}}], "
                f"p = {_p(self.p)} (Holm {_p(self.p_holm)}), n = {self.n}")


def _p(p: float) -> str:
    if not np.isfinite(p):
        return "-"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def paired_arrays(a: dict[int, float], b: dict[int, float] | float) -> tuple[np.ndarray, np.ndarray]:
    """The values of the seeds both have (NaNs dropped), in seed order; ``b`` may be a constant."""
    if isinstance(b, dict):
        seeds = sorted(s for s in a if s in b and np.isfinite(a[s]) and np.isfinite(b[s]))
        return (np.array([a[s] for s in seeds], dtype=float),
                np.array([b[s] for s in seeds], dtype=float))
    seeds = sorted(s for s in a if np.isfinite(a[s]))
    return np.array([a[s] for s in seeds], dtype=float), np.full(len(seeds), float(b))


def _mean_ci(d: np.ndarray) -> tuple[float, float]:
    if np.ptp(d) == 0:
        return float(d[0]), float(d[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.bootstrap((d,), np.mean, confidence_level=0.95, n_resamples=N_RESAMPLES,
                              method="BCa", rng=np.random.default_rng(SEED))
        lo, hi = res.confidence_interval
        if not (np.isfinite(lo) and np.isfinite(hi)):
            res = stats.bootstrap((d,), np.mean, confidence_level=0.95, n_resamples=N_RESAMPLES,
                                  method="percentile", rng=np.random.default_rng(SEED))
            lo, hi = res.confidence_interval
    return float(lo), float(hi)


def mean_ci(values) -> tuple[float, float]:
    """The 95 % bootstrap confidence interval of the mean of ``values`` (NaNs dropped), by the
    same method as the comparisons' (BCa, 9999 resamples, the fixed seed); NaNs for fewer than
    two values."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return float("nan"), float("nan")
    return _mean_ci(x)


def _wilcoxon(d: np.ndarray) -> float:
    """Two-sided Wilcoxon signed-rank p-value: exact without ties (n <= 50), else normal approx."""
    nz = d[d != 0]
    if len(nz) == 0:
        return 1.0
    exact = len(nz) <= 50 and len(np.unique(np.abs(nz))) == len(nz)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(stats.wilcoxon(nz, alternative="two-sided",
                                    method="exact" if exact else "approx").pvalue)


def _var_diff(x, y, axis=-1):
    return np.var(x, axis=axis, ddof=1) - np.var(y, axis=axis, ddof=1)


def compare(label: str, a: dict[int, float], b: dict[int, float] | float, expect: int,
            delta: float | None = None, kind: str = "mean", reason: str = "") -> Comparison:
    """The paired comparison of per-seed values ``a`` and ``b`` (see the module docstring).

    ``reason`` (non-empty) marks it as not tested whatever the data, e.g. runs too short.
    """
    if expect not in (-1, 0, 1):
        raise ValueError(f"expect must be -1, 0 or +1, got {expect!r}")
    if expect == 0 and (delta is None or delta < 0):
        raise ValueError("a comparability claim (expect 0) needs a margin delta >= 0")
    x, y = paired_arrays(a, b)
    n = len(x)
    nan = float("nan")
    mean_a = float(x.mean()) if n else nan
    mean_b = float(y.mean()) if n else nan
    if not reason and n < MIN_PAIRS:
        reason = f"{n} paired seed{'s' if n != 1 else ''}, a test needs {MIN_PAIRS}"
    if reason:
        diff = (float(_var_diff(x, y)) if kind == "variance" and n > 1 else
                float((x - y).mean()) if n and kind == "mean" else nan)
        return Comparison(label, n, mean_a, mean_b, diff, (nan, nan), nan, expect, delta, kind,
                          reason=reason)
    if kind == "mean":
        d = x - y
        diff, ci, p = float(d.mean()), _mean_ci(d), _wilcoxon(d)
    elif kind == "variance":
        diff = float(_var_diff(x, y))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if np.ptp(x) == 0 and np.ptp(y) == 0:
                ci, p = (diff, diff), 1.0
            else:
                boot = stats.bootstrap((x, y), _var_diff, paired=True, vectorized=True,
                                       confidence_level=0.95, n_resamples=N_RESAMPLES,
                                       method="percentile", rng=np.random.default_rng(SEED))
                ci = (float(boot.confidence_interval[0]), float(boot.confidence_interval[1]))
                perm = stats.permutation_test((x, y), _var_diff, permutation_type="samples",
                                              vectorized=True, n_resamples=N_RESAMPLES,
                                              alternative="two-sided",
                                              rng=np.random.default_rng(SEED))
                p = float(perm.pvalue)
    else:
        raise ValueError(f"unknown kind {kind!r}")
    return Comparison(label, n, mean_a, mean_b, diff, ci, p, expect, delta, kind)


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (NaN entries are left out and stay NaN).

    With the m finite p-values sorted, ``p_(1) <= ... <= p_(m)``, the adjusted value of
    the j-th is ``max_{i <= j} min(1, (m - i + 1) p_(i))``.
    """
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = len(idx)
    if m == 0:
        return out
    order = idx[np.argsort(p[idx], kind="stable")]
    running = 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[k]))
        out[k] = running
    return out


def with_holm(comparisons: Sequence[Comparison]) -> list[Comparison]:
    """The comparisons with ``p_holm`` filled in, corrected together."""
    adj = holm([c.p for c in comparisons])
    return [replace(c, p_holm=float(q)) for c, q in zip(comparisons, adj)]


def comparison_verdict(c: Comparison, alpha: float = ALPHA) -> str:
    """``agrees``, ``disagrees``, ``inconclusive`` or ``not tested`` for one comparison."""
    if not c.tested:
        return "not tested"
    significant = np.isfinite(c.p_holm) and c.p_holm < alpha
    if c.expect == 0:
        if c.delta is not None and -c.delta <= c.ci[0] and c.ci[1] <= c.delta:
            return "agrees"
        if significant and abs(c.diff) > (c.delta or 0.0):
            return "disagrees"
        return "inconclusive"
    if significant and np.sign(c.diff) == c.expect:
        return "agrees"
    if significant and np.sign(c.diff) == -c.expect:
        return "disagrees"
    return "inconclusive"


def claim_verdict(parts: Sequence[Comparison], alpha: float = ALPHA) -> str:
    """The verdict of a claim whose main part is ``parts[0]`` (see the module docstring)."""
    if not parts:
        return "not tested"
    verdicts = [comparison_verdict(c, alpha) for c in parts]
    main = verdicts[0]
    if main == "not tested":
        return "not tested"
    if main == "disagrees":
        return "disagrees"
    tested = [v for v in verdicts if v != "not tested"]
    if all(v == "agrees" for v in tested):
        return "agrees"
    if main == "agrees":
        return "partly"
    return "inconclusive"
