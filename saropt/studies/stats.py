"""Paired statistics of the report: comparisons, test families, effect-size verdicts, power.

The rule is stated once, as the report prints it (:data:`RULE`).  Two controllers run on
the same seed see the same world, so per-seed values ``a_s`` and ``b_s`` (``b`` may be a
constant) are compared seed by seed (:func:`compare`): the mean difference, the mean log
ratio or the difference of variances, with a bootstrap interval and a Wilcoxon signed-rank
(variances: paired permutation) p-value, or TOST for comparability (:func:`tost`); Holm
within each family (:func:`adjust`); the verdicts (:func:`comparison_verdict`,
:func:`claim_verdict`), the smallest detectable effect (:func:`detectable`) and a share with
its Wilson interval (:func:`proportion`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize, stats

from saropt.errors import InternalError
from saropt.studies.markdown import section

__all__ = ["ALPHA", "MIN_PAIRS", "RULE", "VERDICTS", "Comparison", "Proportion", "adjust",
           "claim_verdict", "compare", "comparison_verdict", "detectable", "holm", "mean_ci",
           "paired_arrays", "proportion"]

ALPHA = 0.05
"""Significance level, applied to Holm-corrected p-values within a family."""

POWER = 0.8
"""Power of the smallest detectable effect."""

MIN_PAIRS = 6
"""Fewest paired seeds for a test: 2 / 2**6 = 0.031 is the first Wilcoxon p-value below 0.05."""

N_RESAMPLES = 9999
SEED = 20240521
"""Seed of the bootstrap and permutation resampling (results are reproducible)."""

VERDICTS = ("agrees", "agrees in direction only", "partly", "inconclusive", "disagrees",
            "not tested")


@dataclass(frozen=True)
class Comparison:
    """One distinct paired test: ``a`` against ``b`` over seeds, with the paper's expectation.

    ``expect`` is +1 (the paper says a > b), -1 (a < b) or 0 (comparable within
    ``margin``).  ``diff`` is the effect on the test's scale (mean difference, mean log
    ratio, variance difference), ``ci`` its 95 % interval, ``paper`` the paper's effect
    on that scale (None: the paper states a direction only), ``p`` the raw p-value (the
    TOST p-value for ``expect = 0``), ``p_adj`` the Holm p-value within ``family``,
    ``mde`` the smallest effect detectable at 80 % power, ``reason`` why it was not tested;
    ``ident`` names the test, ``duplicate`` marks a test already made in another family
    (it reuses that family's Holm p-value and is not counted again).
    """

    label: str
    n: int
    mean_a: float
    mean_b: float
    diff: float
    ci: tuple[float, float]
    p: float
    expect: int
    margin: float | None = None
    paper: float | None = None
    kind: str = "mean"
    family: str = ""
    p_adj: float = float("nan")
    mde: float = float("nan")
    reason: str = ""
    ident: tuple = ()
    duplicate: bool = False

    @property
    def tested(self) -> bool:
        return not self.reason

    def show(self, v: float, fmt: str = ".3g") -> str:
        """A value of this test's scale as the report writes it (ratios for log ratios)."""
        if not np.isfinite(v):
            return "-"
        return f"x{np.exp(v):{fmt}}" if self.kind == "log_ratio" else f"{v:+{fmt}}"

    def text(self, fmt: str = ".3g") -> str:
        """Effect, interval, paper's effect, p-values, family, power; or why not tested."""
        if not self.tested:
            return f"not tested ({self.reason})"
        what = {"variance": "var diff", "log_ratio": "ratio"}.get(self.kind, "diff")
        out = f"{what} {self.show(self.diff, fmt)} [{self.show(self.ci[0], fmt)}, {self.show(self.ci[1], fmt)}]"
        if self.paper is not None:
            out += f", paper {self.show(self.paper, fmt)}"
        if self.expect == 0:
            out += f", margin ±{self.margin:{fmt}}, TOST p = {_p(self.p)}"
        else:
            out += f", p = {_p(self.p)}"
        out += f" (Holm {_p(self.p_adj)} in family {self.family}), n = {self.n}"
        if np.isfinite(self.mde):
            out += f", detectable at 80 %: ±{self.mde:{fmt}}" if self.kind != "log_ratio" else (
                f", detectable at 80 %: x{np.exp(-self.mde):{fmt}}..x{np.exp(self.mde):{fmt}}")
        return out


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


def _bootstrap(data: tuple, statistic, **kw) -> tuple[float, float]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for method in ("BCa", "percentile"):
            res = stats.bootstrap(data, statistic, confidence_level=0.95, n_resamples=N_RESAMPLES,
                                  method=method, rng=np.random.default_rng(SEED), **kw)
            lo, hi = res.confidence_interval
            if np.isfinite(lo) and np.isfinite(hi):
                break
    return float(lo), float(hi)


def mean_ci(values) -> tuple[float, float]:
    """The 95 % bootstrap interval of the mean of ``values`` (NaNs dropped), by the method of
    the comparisons; NaNs for fewer than two values."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return float("nan"), float("nan")
    if np.ptp(x) == 0:
        return float(x[0]), float(x[0])
    return _bootstrap((x,), np.mean)


def _wilcoxon(d: np.ndarray, alternative: str = "two-sided") -> float:
    """Wilcoxon signed-rank p-value of ``d``: exact without ties (n <= 50), else normal approx."""
    nz = d[d != 0]
    if len(nz) == 0:
        return 1.0
    exact = len(nz) <= 50 and len(np.unique(np.abs(nz))) == len(nz)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(stats.wilcoxon(nz, alternative=alternative,
                                    method="exact" if exact else "approx").pvalue)


def tost(d: np.ndarray, margin: float) -> float:
    """TOST p-value that the mean of ``d`` lies inside ``(-margin, margin)``: two one-sided
    Wilcoxon tests of ``d + margin > 0`` and ``d - margin < 0``, the larger p-value."""
    return max(_wilcoxon(d + margin, "greater"), _wilcoxon(d - margin, "less"))


def detectable(d: np.ndarray, alpha: float = ALPHA, power: float = POWER) -> float:
    """Smallest |mean difference| a two-sided paired t-test detects with ``power``, for the
    spread of ``d`` (NaN for fewer than 2 values or no spread)."""
    n = len(d)
    sd = float(np.std(d, ddof=1)) if n > 1 else float("nan")
    if not (np.isfinite(sd) and sd > 0):
        return float("nan")
    df = n - 1
    crit = stats.t.ppf(1 - alpha / 2, df)

    def gap(nc: float) -> float:
        lower = float(stats.nct.cdf(-crit, df, nc))  # NaN where it underflows
        return float(stats.nct.sf(crit, df, nc)) + (lower if np.isfinite(lower) else 0.0) - power

    nc = optimize.brentq(gap, 0.0, 10.0)
    return nc * sd / np.sqrt(n)


def _var_diff(x, y, axis=-1):
    return np.var(x, axis=axis, ddof=1) - np.var(y, axis=axis, ddof=1)


def _variance_test(x: np.ndarray, y: np.ndarray) -> tuple[float, tuple[float, float], float]:
    diff = float(_var_diff(x, y))
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        return diff, (diff, diff), 1.0
    ci = _bootstrap((x, y), _var_diff, paired=True, vectorized=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        perm = stats.permutation_test((x, y), _var_diff, permutation_type="samples", vectorized=True,
                                      n_resamples=N_RESAMPLES, alternative="two-sided",
                                      rng=np.random.default_rng(SEED))
    return diff, ci, float(perm.pvalue)


def compare(label: str, a: dict[int, float], b: dict[int, float] | float, expect: int,
            margin: float | None = None, paper: float | None = None, kind: str = "mean",
            family: str = "", reason: str = "") -> Comparison:
    """The paired comparison of per-seed values ``a`` and ``b`` (see the module docstring).

    ``reason`` (non-empty) marks it as not tested whatever the data (runs too short,
    runs that do not vary).
    """
    if expect not in (-1, 0, 1):
        raise InternalError(f"expect must be -1, 0 or +1, got {expect!r}")
    if expect == 0 and (margin is None or margin < 0):
        raise InternalError("a comparability claim (expect 0) needs a margin >= 0")
    if kind not in ("mean", "log_ratio", "variance"):
        raise InternalError(f"unknown kind {kind!r}")
    x, y = paired_arrays(a, b)
    if kind == "log_ratio":
        keep = (x > 0) & (y > 0)
        x, y = x[keep], y[keep]
    n = len(x)
    nan = float("nan")
    mean_a, mean_b = (float(x.mean()), float(y.mean())) if n else (nan, nan)
    if not reason and n < MIN_PAIRS:
        reason = f"{n} paired seed{'s' if n != 1 else ''}, a test needs {MIN_PAIRS}"
    base = dict(label=label, n=n, mean_a=mean_a, mean_b=mean_b, expect=expect, margin=margin,
                paper=paper, kind=kind, family=family)
    if kind == "variance":
        if reason:
            return Comparison(diff=float(_var_diff(x, y)) if n > 1 else nan, ci=(nan, nan), p=nan,
                              reason=reason, **base)
        diff, ci, p = _variance_test(x, y)
        return Comparison(diff=diff, ci=ci, p=p, **base)
    d = np.log(x / y) if kind == "log_ratio" else x - y
    if reason:
        return Comparison(diff=float(d.mean()) if n else nan, ci=(nan, nan), p=nan, reason=reason,
                          **base)
    p = tost(d, margin) if expect == 0 else _wilcoxon(d)
    return Comparison(diff=float(d.mean()), ci=mean_ci(d), p=p, mde=detectable(d), **base)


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
    out[order] = np.maximum.accumulate(np.minimum(1.0, (m - np.arange(m)) * p[order]))
    return out


def adjust(comparisons: Sequence[Comparison]) -> list[Comparison]:
    """The comparisons with ``p_adj`` filled in: Holm within each ``family`` (of each
    scenario: a family is named per scenario by the first element of ``ident``)."""
    out = list(comparisons)

    def key(c: Comparison) -> tuple:
        return (c.ident[0] if c.ident else "", c.family)

    for fam in dict.fromkeys(key(c) for c in out):
        idx = [i for i, c in enumerate(out) if key(c) == fam]
        for i, q in zip(idx, holm([out[i].p for i in idx])):
            out[i] = replace(out[i], p_adj=float(q))
    return out


def comparison_verdict(c: Comparison, alpha: float = ALPHA) -> str:
    """The verdict of one comparison by the rule of the module docstring."""
    if not c.tested:
        return "not tested"
    significant = np.isfinite(c.p_adj) and c.p_adj < alpha
    lo, hi = c.ci
    m = c.margin or 0.0
    if c.expect == 0:
        if significant:
            return "agrees"
        return "disagrees" if lo > m or hi < -m else "inconclusive"
    if significant and np.sign(c.diff) == c.expect:
        if c.paper is None or lo - m <= c.paper <= hi + m:
            return "agrees"
        return "agrees in direction only"
    if significant:
        return "disagrees"
    if c.paper is not None and not lo - m <= c.paper <= hi + m:
        return "disagrees"
    return "inconclusive"


def why(c: Comparison, alpha: float = ALPHA) -> str:
    """A few words on a disagreement: which way it goes."""
    v = comparison_verdict(c, alpha)
    if v != "disagrees" or c.expect == 0:
        return ""
    if np.isfinite(c.p_adj) and c.p_adj < alpha:
        return "significant the other way"
    return "the paper's effect is excluded"


def claim_verdict(parts: Sequence[Comparison], alpha: float = ALPHA) -> str:
    """The verdict of a claim whose main part is ``parts[0]``: its main part's verdict,
    *agrees* only if every tested part agrees, *partly* when the main part agrees (in
    direction at least) and another part does not, *not tested* without a tested main part."""
    if not parts:
        return "not tested"
    verdicts = [comparison_verdict(c, alpha) for c in parts]
    main = verdicts[0]
    if main in ("not tested", "disagrees", "inconclusive"):
        return main
    tested = {v for v in verdicts if v != "not tested"}
    if tested == {"agrees"}:
        return "agrees"
    if tested <= {"agrees", "agrees in direction only"}:
        return "agrees in direction only"
    return "partly"


@dataclass(frozen=True)
class Proportion:
    """``k`` of ``n`` runs, with the 95 % Wilson interval."""

    k: int
    n: int
    lo: float
    hi: float

    def text(self) -> str:
        if self.n == 0:
            return "no runs"
        return f"{self.k}/{self.n} = {self.k / self.n:.2f} [{self.lo:.2f}, {self.hi:.2f}]"


def proportion(k: int, n: int) -> Proportion:
    """``k`` of ``n`` with the Wilson interval (NaNs for n = 0)."""
    if n == 0:
        return Proportion(0, 0, float("nan"), float("nan"))
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=0.95, method="wilson")
    return Proportion(int(k), int(n), float(ci.low), float(ci.high))


TYPICAL = 0.5
"""A story element "happens" when it holds in more than this share of the runs."""


def story_verdict(p: Proportion, paper: bool | None) -> str:
    """A story element against the paper's yes/no: *agrees* when the Wilson interval lies on
    the paper's side of :data:`TYPICAL` (it is what typically happens, or typically does
    not), *disagrees* when it lies on the other side, else *inconclusive*."""
    if paper is None or p.n < MIN_PAIRS:
        return "not tested"
    above, below = p.lo > TYPICAL, p.hi < TYPICAL
    if (above and paper) or (below and not paper):
        return "agrees"
    if above or below:
        return "disagrees"
    return "inconclusive"


RULE = section("rule", typical=TYPICAL, min_pairs=MIN_PAIRS)[0]
"""The rule, as the report states it at the top."""
