"""Comparing two proportions the way the thesis does (§3.5, §4.3.4): tests, effect size and power.

The study asks "what fraction of trials in condition A were judged human-generated, and is it larger than in
condition B?". Samples are small (the thesis had 16 and 17 judgements), so next to the large-sample
two-proportion z-test we report Fisher's and Boschloo's exact tests; Boschloo's is uniformly more powerful
than Fisher's and is the one the thesis used.

Effect size is Cohen's h as Cohen (1988) defines it, ``h = 2·asin(√p1) − 2·asin(√p2)``. The thesis (eq. 3.7)
prints it without the factor 2, but its reported value (h ≈ 0.86 for 15/17 vs 8/16) is Cohen's, with the 2.
We report the signed value (positive when p1 > p2) and its magnitude. Power uses statsmodels'
``NormalIndPower`` with that h, i.e. the normal approximation on the arcsine scale, which is how G*Power and
Cohen's tables compute it.

Boschloo's test is exact only for small tables: scipy's ``boschloo_exact`` scores every one of the
(n1+1)·(n2+1) possible tables, which takes seconds at 150 per group and minutes at 1,000. Above
:data:`BOSCHLOO_EXACT_TABLES` tables, ``boschloo_p`` is Fisher's mid-p instead (``boschloo_method`` says
which), the approximation Lydersen, Fagerland & Laake (2009, Statistics in Medicine 28:1159–1175) recommend in
place of the unconditional exact tests; ``bench/boschloo.py`` compares the two where both run.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from statistics import NormalDist
from typing import Any, Literal

from packseq._extras import require
from packseq.errors import InputError

Alternative = Literal["two-sided", "greater", "less"]
ALTERNATIVES: tuple[str, ...] = ("two-sided", "greater", "less")
"""The alternative hypotheses every test accepts (about p1 relative to p2)."""
# statsmodels names the one-sided alternatives differently from scipy.
_STATSMODELS_ALTERNATIVE = {"two-sided": "two-sided", "greater": "larger", "less": "smaller"}
MAX_N_PER_GROUP = 10**12
"""Largest group size the power analysis works with; an effect needing more is refused, not searched for."""
MAX_COMPARE_TRIALS = 1_000_000
"""Largest group ``compare`` accepts (Fisher's test enumerates up to that many tables: well under a second)."""
BOSCHLOO_EXACT_TABLES = 101 * 101
"""Boschloo's test is exact while (n1+1)·(n2+1) is at most this (100 per group for equal groups: a fraction of a
second, where 150 takes a second or more and 1,000 minutes); beyond it ``boschloo_p`` is Fisher's mid-p."""
_PROPORTION = re.compile(r"^\s*(\d+)\s*/\s*(\d+)\s*$")

__all__ = [
    "ALTERNATIVES",
    "BOSCHLOO_EXACT_TABLES",
    "MAX_COMPARE_TRIALS",
    "Comparison",
    "cohens_h",
    "compare",
    "fisher_mid_p",
    "magnitude",
    "n_per_group",
    "parse_proportion",
    "power",
]


def parse_proportion(text: str) -> tuple[int, int]:
    """``"15/17"`` -> ``(15, 17)``; anything else is an :class:`InputError` naming the value."""
    match = _PROPORTION.match(text)
    if match is None:
        raise InputError(f"expected a proportion like 15/17 (successes/trials), got {text!r}")
    k, n = int(match.group(1)), int(match.group(2))
    _check_counts(k, n, text)
    return k, n


def _check_counts(k: int, n: int, label: str) -> None:
    if n < 1:
        raise InputError(f"proportion {label!r}: the number of trials must be at least 1, got {n}")
    if k < 0 or k > n:
        raise InputError(f"proportion {label!r}: successes must be between 0 and the number of trials {n}, got {k}")


def _check_alternative(alternative: str) -> None:
    if alternative not in ALTERNATIVES:
        raise InputError(f"alternative must be one of {', '.join(ALTERNATIVES)}, got {alternative!r}")


def _check_alpha(alpha: float) -> None:
    if not 0.0 < alpha < 1.0:
        raise InputError(f"alpha must be strictly between 0 and 1, got {alpha}")


def cohens_h(p1: float, p2: float) -> float:
    """Cohen's h, signed: ``2·asin(√p1) − 2·asin(√p2)`` (positive when p1 > p2)."""
    for p in (p1, p2):
        if not 0.0 <= p <= 1.0:
            raise InputError(f"a proportion must be between 0 and 1, got {p}")
    return 2.0 * math.asin(math.sqrt(p1)) - 2.0 * math.asin(math.sqrt(p2))


def magnitude(h: float) -> str:
    """Cohen's verbal label for |h|: 0.2 small, 0.5 medium, 0.8 large."""
    size = abs(h)
    if size >= 0.8:
        return "large"
    if size >= 0.5:
        return "medium"
    if size >= 0.2:
        return "small"
    return "negligible"


def power(h: float, n1: int, n2: int, *, alpha: float = 0.05, alternative: str = "two-sided") -> float:
    """Power of the two-proportion comparison with effect size ``h`` (signed) and groups of n1 and n2."""
    require("study", "statsmodels", feature="the power analysis")
    from statsmodels.stats.power import NormalIndPower

    _check_alternative(alternative)
    _check_alpha(alpha)
    if not (1 <= n1 <= MAX_N_PER_GROUP and 1 <= n2 <= MAX_N_PER_GROUP):
        raise InputError(f"group sizes must be from 1 to {MAX_N_PER_GROUP:.0e}, got {n1} and {n2}")
    value = NormalIndPower().power(
        effect_size=h, nobs1=n1, alpha=alpha, ratio=n2 / n1, alternative=_STATSMODELS_ALTERNATIVE[alternative]
    )
    return float(value)


def n_per_group(
    h: float, *, target_power: float = 0.8, alpha: float = 0.05, alternative: str = "two-sided"
) -> int | None:
    """Smallest equal group size reaching ``target_power``; ``None`` when no size can (h = 0, or a one-sided
    alternative pointing the other way from h)."""
    _check_alternative(alternative)
    _check_alpha(alpha)
    if not 0.0 < target_power < 1.0:
        raise InputError(f"target power must be strictly between 0 and 1, got {target_power}")
    if h == 0.0 or (alternative == "greater" and h < 0) or (alternative == "less" and h > 0):
        return None
    # Normal-approximation start, 2·((z_alpha + z_power)/|h|)², then step to the exact integer with the power
    # function itself (statsmodels' solve_power fails for very large h, where n is below 2).
    tail = alpha / 2 if alternative == "two-sided" else alpha
    z = NormalDist().inv_cdf(1 - tail) + NormalDist().inv_cdf(target_power)
    estimate = 2 * (z / abs(h)) ** 2 if z > 0 else 1.0
    if estimate > MAX_N_PER_GROUP / 2:
        raise InputError(
            f"effect size h = {h:+.3g} is too small: about {estimate:.1e} trials per condition would be needed "
            f"(more than {MAX_N_PER_GROUP:.0e}); no study of that size is practical"
        )

    def enough(n: int) -> bool:
        return power(h, n, n, alpha=alpha, alternative=alternative) >= target_power

    # Bracket the answer around the estimate, then bisect: O(log n) power evaluations, however large n is.
    low, high = max(1, math.floor(estimate * 0.9)), max(1, math.ceil(estimate * 1.1))
    while low > 1 and enough(low):
        low = max(1, low // 2)
    while not enough(high):
        low, high = high, high * 2
        if high > MAX_N_PER_GROUP:
            raise InputError(f"effect size h = {h:+.3g}: no group size up to {MAX_N_PER_GROUP:.0e} reaches the power")
    if enough(low):
        return low
    while high - low > 1:  # enough(high) and not enough(low)
        middle = (low + high) // 2
        low, high = (low, middle) if enough(middle) else (middle, high)
    return high


@dataclass(frozen=True)
class Comparison:
    """Everything ``packseq stats compare`` reports about group 1 (k1 of n1) versus group 2 (k2 of n2)."""

    k1: int
    n1: int
    k2: int
    n2: int
    alternative: str
    alpha: float
    p1: float
    p2: float
    z: float
    z_p: float
    fisher_p: float
    boschloo_p: float
    boschloo_method: str
    cohens_h: float
    abs_h: float
    magnitude: str
    power: float
    n_for_80_power: int | None
    small_sample: bool

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (the keys ``stats compare --json`` prints)."""
        return asdict(self)


def _z_test(k1: int, n1: int, k2: int, n2: int, alternative: str) -> tuple[float, float]:
    """Pooled two-proportion z-test (statsmodels). When the pooled proportion is 0 or 1 both groups are
    identical, the statistic is 0/0 and there is no evidence against H0: report z = 0, p = 1."""
    require("study", "statsmodels", feature="the two-proportion z-test")
    from statsmodels.stats.proportion import proportions_ztest

    pooled = (k1 + k2) / (n1 + n2)
    if pooled in (0.0, 1.0):
        return 0.0, 1.0
    z, p = proportions_ztest([k1, k2], [n1, n2], alternative=_STATSMODELS_ALTERNATIVE[alternative])
    return float(z), float(p)


def fisher_mid_p(k1: int, n1: int, k2: int, n2: int, *, alternative: str = "two-sided") -> float:
    """Fisher's mid-p: the conditional (hypergeometric) p-value counting the observed table's own probability
    half. It stands in for Boschloo's test on large tables (see the module docstring), so its two-sided value is,
    like scipy's Boschloo, twice the smaller one-sided one. A table whose margins allow only itself (no
    successes or no failures at all) gives 1, as the exact tests do."""
    import numpy as np
    from scipy.special import gammaln

    _check_counts(k1, n1, f"{k1}/{n1}")
    _check_counts(k2, n2, f"{k2}/{n2}")
    _check_alternative(alternative)
    successes = k1 + k2
    low, high = max(0, successes - n2), min(successes, n1)
    if low == high:
        return 1.0

    def log_comb(n: int, k: Any) -> Any:
        return gammaln(n + 1) - gammaln(k + 1) - gammaln(n - k + 1)

    x = np.arange(low, high + 1, dtype=np.float64)
    log_pmf = log_comb(n1, x) + log_comb(n2, successes - x) - log_comb(n1 + n2, successes)
    pmf = np.exp(log_pmf - log_pmf.max())
    pmf /= pmf.sum()  # the gammaln terms carry rounding of about 1e-12; renormalising keeps the sum exactly 1
    i = k1 - low
    greater = pmf[i + 1 :].sum() + 0.5 * pmf[i]
    less = pmf[:i].sum() + 0.5 * pmf[i]
    value = {"greater": greater, "less": less}.get(alternative, 2 * min(greater, less))
    return float(min(1.0, max(0.0, value)))


def compare(k1: int, n1: int, k2: int, n2: int, *, alternative: str = "two-sided", alpha: float = 0.05) -> Comparison:
    """Compare the proportions k1/n1 and k2/n2 with the z-test, Fisher, Boschloo, Cohen's h and power.

    ``alternative`` is about p1 relative to p2: ``"greater"`` tests H1: p1 > p2 (the thesis's Beam-3 versus
    Beam-N), ``"less"`` H1: p1 < p2, ``"two-sided"`` H1: p1 ≠ p2. Boschloo's p is exact up to
    :data:`BOSCHLOO_EXACT_TABLES` tables and Fisher's mid-p beyond (``boschloo_method``).
    """
    from scipy.stats import boschloo_exact, fisher_exact

    _check_counts(k1, n1, f"{k1}/{n1}")
    _check_counts(k2, n2, f"{k2}/{n2}")
    for k, n in ((k1, n1), (k2, n2)):
        if n > MAX_COMPARE_TRIALS:
            raise InputError(
                f"proportion '{k}/{n}': at most {MAX_COMPARE_TRIALS:,} trials per group; "
                "use 'packseq stats power' for planning larger studies"
            )
    _check_alternative(alternative)
    _check_alpha(alpha)
    p1, p2 = k1 / n1, k2 / n2
    # Columns are the two groups, the first row the successes: scipy's convention for both exact tests.
    table = [[k1, k2], [n1 - k1, n2 - k2]]
    z, z_p = _z_test(k1, n1, k2, n2, alternative)
    fisher_p = float(fisher_exact(table, alternative=alternative).pvalue)
    if (n1 + 1) * (n2 + 1) <= BOSCHLOO_EXACT_TABLES:
        boschloo_method = "exact"
        boschloo_p = float(boschloo_exact(table, alternative=alternative).pvalue)
        if math.isnan(boschloo_p):  # scipy gives nan only for degenerate tables, where nothing can be rejected
            boschloo_p = 1.0
    else:
        boschloo_method = "mid-p"
        boschloo_p = fisher_mid_p(k1, n1, k2, n2, alternative=alternative)
    h = cohens_h(p1, p2)
    pooled = (k1 + k2) / (n1 + n2)
    expected = (pooled * n1, (1 - pooled) * n1, pooled * n2, (1 - pooled) * n2)
    return Comparison(
        k1=k1,
        n1=n1,
        k2=k2,
        n2=n2,
        alternative=alternative,
        alpha=alpha,
        p1=p1,
        p2=p2,
        z=z,
        z_p=z_p,
        fisher_p=min(1.0, fisher_p),
        boschloo_p=min(1.0, boschloo_p),
        boschloo_method=boschloo_method,
        cohens_h=h,
        abs_h=abs(h),
        magnitude=magnitude(h),
        power=power(h, n1, n2, alpha=alpha, alternative=alternative),
        n_for_80_power=n_per_group(h, target_power=0.8, alpha=alpha, alternative=alternative),
        small_sample=min(expected) < 5,
    )
