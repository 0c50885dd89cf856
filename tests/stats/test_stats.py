"""packseq.stats against scipy/statsmodels and against values computed by hand from the formulas."""

from __future__ import annotations

import json
import math
from statistics import NormalDist

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import boschloo_exact, fisher_exact
from statsmodels.stats.power import NormalIndPower
from statsmodels.stats.proportion import proportions_ztest

from packseq import stats
from packseq.cli.main import main
from packseq.errors import InputError

PHI = NormalDist()


def hand_h(p1: float, p2: float) -> float:
    # 2·asin(√p) == acos(1 − 2p): an identity independent of the implementation's formula.
    return math.acos(1 - 2 * p1) - math.acos(1 - 2 * p2)


def hand_fisher_greater(k1: int, n1: int, k2: int, n2: int) -> float:
    """P(X ≥ k1) for the hypergeometric count of successes in group 1 given the margins."""
    successes, total = k1 + k2, n1 + n2
    denominator = math.comb(total, n1)
    return sum(math.comb(successes, x) * math.comb(total - successes, n1 - x) for x in range(k1, n1 + 1)) / denominator


def test_thesis_beam3_vs_beamn_one_sided() -> None:
    result = stats.compare(15, 17, 8, 16, alternative="greater")
    # The thesis (§4.3.4) reports Boschloo p ≈ 0.01, h ≈ 0.86 and power ≈ 79%.
    assert result.boschloo_p == pytest.approx(0.01, abs=0.0015)
    assert result.cohens_h == pytest.approx(0.86, abs=0.015)
    assert result.power == pytest.approx(0.79, abs=0.02)
    assert result.boschloo_p < result.fisher_p  # Boschloo is uniformly more powerful than Fisher
    assert result.small_sample  # only 2 "computer" answers for Beam-3
    assert result.magnitude == "large"


def test_cohens_h_is_cohens_with_the_factor_two() -> None:
    assert stats.cohens_h(15 / 17, 0.5) == pytest.approx(hand_h(15 / 17, 0.5), rel=1e-12)
    assert stats.cohens_h(1.0, 0.0) == pytest.approx(math.pi)
    assert stats.cohens_h(0.5, 0.0) == pytest.approx(math.pi / 2)
    # Cohen (1988), table 6.2.1: p = .65 vs .45 gives h = .40.
    assert stats.cohens_h(0.65, 0.45) == pytest.approx(0.40, abs=0.005)
    assert stats.cohens_h(0.3, 0.7) == pytest.approx(-stats.cohens_h(0.7, 0.3))


@pytest.mark.parametrize("alternative", stats.ALTERNATIVES)
@pytest.mark.parametrize("counts", [(15, 17, 8, 16), (7, 30, 26, 33), (3, 10, 9, 12), (20, 20, 0, 20)])
def test_matches_scipy_and_statsmodels(counts: tuple[int, int, int, int], alternative: str) -> None:
    k1, n1, k2, n2 = counts
    result = stats.compare(k1, n1, k2, n2, alternative=alternative)
    table = [[k1, k2], [n1 - k1, n2 - k2]]
    sm_alt = {"two-sided": "two-sided", "greater": "larger", "less": "smaller"}[alternative]
    assert result.fisher_p == pytest.approx(fisher_exact(table, alternative=alternative).pvalue)
    assert result.boschloo_p == pytest.approx(boschloo_exact(table, alternative=alternative).pvalue)
    assert result.z_p == pytest.approx(proportions_ztest([k1, k2], [n1, n2], alternative=sm_alt)[1])
    h = hand_h(k1 / n1, k2 / n2)
    assert result.cohens_h == pytest.approx(h)
    expected_power = NormalIndPower().power(h, nobs1=n1, alpha=0.05, ratio=n2 / n1, alternative=sm_alt)
    assert result.power == pytest.approx(expected_power)


def test_z_test_by_hand() -> None:
    k1, n1, k2, n2 = 15, 17, 8, 16
    pooled = (k1 + k2) / (n1 + n2)
    z = (k1 / n1 - k2 / n2) / math.sqrt(pooled * (1 - pooled) * (1 / n1 + 1 / n2))
    greater = stats.compare(k1, n1, k2, n2, alternative="greater")
    assert greater.z == pytest.approx(z)
    assert greater.z_p == pytest.approx(1 - PHI.cdf(z))
    assert stats.compare(k1, n1, k2, n2).z_p == pytest.approx(2 * (1 - PHI.cdf(z)))


def test_fisher_by_hand() -> None:
    assert stats.compare(15, 17, 8, 16, alternative="greater").fisher_p == pytest.approx(
        hand_fisher_greater(15, 17, 8, 16)
    )
    assert stats.compare(3, 10, 9, 12, alternative="greater").fisher_p == pytest.approx(
        hand_fisher_greater(3, 10, 9, 12)
    )


def test_power_by_hand() -> None:
    h, n1, n2, alpha = stats.cohens_h(15 / 17, 0.5), 17, 16, 0.05
    spread = h * math.sqrt(n1 * n2 / (n1 + n2))
    one_sided = 1 - PHI.cdf(PHI.inv_cdf(1 - alpha) - spread)
    crit = PHI.inv_cdf(1 - alpha / 2)
    two_sided = (1 - PHI.cdf(crit - spread)) + PHI.cdf(-crit - spread)
    assert stats.power(h, n1, n2, alpha=alpha, alternative="greater") == pytest.approx(one_sided, rel=1e-9)
    assert stats.power(h, n1, n2, alpha=alpha) == pytest.approx(two_sided, rel=1e-9)
    assert stats.power(-h, n1, n2, alpha=alpha, alternative="less") == pytest.approx(one_sided, rel=1e-9)


@pytest.mark.parametrize(
    ("p1", "p2", "alternative"), [(0.88, 0.5, "greater"), (0.79, 0.07, "two-sided"), (0.6, 0.5, "greater")]
)
def test_n_for_80_power_by_hand(p1: float, p2: float, alternative: str) -> None:
    h = hand_h(p1, p2)
    z_alpha = PHI.inv_cdf(1 - (0.05 if alternative == "greater" else 0.025))
    approx = 2 * ((z_alpha + PHI.inv_cdf(0.8)) / h) ** 2  # ignores the far tail of a two-sided test
    n = stats.n_per_group(h, alternative=alternative)
    assert n is not None
    assert math.ceil(approx) - 1 <= n <= math.ceil(approx)
    assert stats.power(h, n, n, alternative=alternative) >= 0.8
    assert stats.power(h, n - 1, n - 1, alternative=alternative) < 0.8
    sm_alt = "larger" if alternative == "greater" else "two-sided"
    assert n == math.ceil(NormalIndPower().solve_power(h, alpha=0.05, power=0.8, ratio=1.0, alternative=sm_alt))


def test_88_versus_50_needs_17_per_group() -> None:
    # The number docs/study.md quotes: 2·((z.95 + z.80)/h)² = 16.6 for h = 0.8635.
    assert stats.n_per_group(stats.cohens_h(0.88, 0.5), alternative="greater") == 17


def test_n_for_80_power_impossible() -> None:
    assert stats.n_per_group(0.0) is None
    assert stats.n_per_group(0.5, alternative="less") is None
    assert stats.compare(5, 10, 5, 10).n_for_80_power is None


def test_degenerate_tables() -> None:
    same = stats.compare(5, 5, 7, 7)
    assert (same.z, same.z_p, same.fisher_p, same.boschloo_p, same.cohens_h) == (0.0, 1.0, 1.0, 1.0, 0.0)
    none = stats.compare(0, 4, 0, 9, alternative="greater")
    assert none.boschloo_p == 1.0 and none.z_p == 1.0


@settings(max_examples=40, deadline=None)
@given(
    n1=st.integers(1, 25),
    n2=st.integers(1, 25),
    f1=st.floats(0, 1),
    f2=st.floats(0, 1),
)
def test_swapping_groups_swaps_the_alternative(n1: int, n2: int, f1: float, f2: float) -> None:
    k1, k2 = round(f1 * n1), round(f2 * n2)
    forward = stats.compare(k1, n1, k2, n2, alternative="greater")
    backward = stats.compare(k2, n2, k1, n1, alternative="less")
    assert forward.fisher_p == pytest.approx(backward.fisher_p)
    assert forward.boschloo_p == pytest.approx(backward.boschloo_p, abs=1e-9)
    assert forward.cohens_h == pytest.approx(-backward.cohens_h)
    for p in (forward.z_p, forward.fisher_p, forward.boschloo_p, forward.power):
        assert 0.0 <= p <= 1.0


@pytest.mark.parametrize("text", ["16/15", "a/b", "3", "-1/4", "1/0", "1.5/3", ""])
def test_parse_rejects_bad_proportions(text: str) -> None:
    with pytest.raises(InputError, match="proportion"):
        stats.parse_proportion(text)


def test_bad_alternative_and_alpha() -> None:
    with pytest.raises(InputError, match="alternative"):
        stats.compare(1, 2, 1, 2, alternative="bigger")
    with pytest.raises(InputError, match="alpha"):
        stats.compare(1, 2, 1, 2, alpha=0)


def test_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stats", "compare", "15/17", "8/16", "--alternative", "greater", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("z_p", "fisher_p", "boschloo_p", "cohens_h", "power", "n_for_80_power"):
        assert key in data
    assert data["alternative"] == "greater"
    assert data["n_for_80_power"] == stats.n_per_group(data["cohens_h"], alternative="greater")


def test_cli_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stats", "compare", "15/17", "8/16"]) == 0
    out = capsys.readouterr().out
    assert "Boschloo" in out and "Cohen's h" in out and "88.2%" in out


@pytest.mark.parametrize("args", [["16/15", "8/16"], ["a/b", "8/16"], ["15/17", "8/16", "--alpha", "1.5"]])
def test_cli_bad_input_is_one_line(capsys: pytest.CaptureFixture[str], args: list[str]) -> None:
    assert main(["stats", "compare", *args]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err


def test_cli_power_plans_a_study(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stats", "power", "0.88", "0.5", "--alternative", "greater", "--n", "24", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["n_per_group"] == 17
    assert data["cohens_h"] == pytest.approx(hand_h(0.88, 0.5))
    h = hand_h(0.88, 0.5)
    assert data["power_at_n"] == pytest.approx(1 - PHI.cdf(PHI.inv_cdf(0.95) - h * math.sqrt(12)))
    assert main(["stats", "power", "0.88", "0.5"]) == 0
    assert "22 trials per condition" in capsys.readouterr().out
    assert main(["stats", "power", "1.2", "0.5"]) == 1
    assert "between 0 and 1" in capsys.readouterr().err


def hand_mid_p_greater(k1: int, n1: int, k2: int, n2: int) -> float:
    """P(X > k1) + P(X = k1)/2 for the hypergeometric count of successes in group 1, from binomial coefficients."""
    successes, total = k1 + k2, n1 + n2
    denominator = math.comb(total, n1)

    def pmf(x: int) -> float:
        return math.comb(successes, x) * math.comb(total - successes, n1 - x) / denominator

    return sum(pmf(x) for x in range(k1 + 1, min(n1, successes) + 1)) + pmf(k1) / 2


@pytest.mark.parametrize("counts", [(15, 17, 8, 16), (3, 10, 9, 12), (130, 400, 101, 380)])
def test_mid_p_by_hand(counts: tuple[int, int, int, int]) -> None:
    k1, n1, k2, n2 = counts
    greater = hand_mid_p_greater(k1, n1, k2, n2)
    less = hand_mid_p_greater(k2, n2, k1, n1)  # swapping the groups turns "less" into "greater"
    assert stats.fisher_mid_p(k1, n1, k2, n2, alternative="greater") == pytest.approx(greater, rel=1e-9)
    assert stats.fisher_mid_p(k1, n1, k2, n2, alternative="less") == pytest.approx(less, rel=1e-9)
    assert stats.fisher_mid_p(k1, n1, k2, n2) == pytest.approx(min(1.0, 2 * min(greater, less)), rel=1e-9)
    assert stats.fisher_mid_p(0, n1, 0, n2) == 1.0  # only one table has these margins


@pytest.mark.parametrize(("counts", "alternative"), [((40, 100, 27, 100), "two-sided"), ((36, 90, 24, 100), "greater")])
def test_mid_p_is_close_to_boschloo_where_both_run(counts: tuple[int, int, int, int], alternative: str) -> None:
    # Near the significance boundary at the exact limit, where the approximation takes over (bench/boschloo.py
    # measures many more tables).
    k1, n1, k2, n2 = counts
    exact = boschloo_exact([[k1, k2], [n1 - k1, n2 - k2]], alternative=alternative).pvalue
    assert 0.005 < exact < 0.2
    assert stats.fisher_mid_p(k1, n1, k2, n2, alternative=alternative) == pytest.approx(exact, abs=0.015)


def test_boschloo_is_exact_up_to_the_limit_then_mid_p() -> None:
    side = math.isqrt(stats.BOSCHLOO_EXACT_TABLES) - 1
    at_limit = stats.compare(side // 3, side, side // 2, side)
    assert at_limit.boschloo_method == "exact"
    table = [[side // 3, side // 2], [side - side // 3, side - side // 2]]
    assert at_limit.boschloo_p == pytest.approx(boschloo_exact(table).pvalue)
    beyond = stats.compare(side // 3, side + 1, side // 2, side)
    assert beyond.boschloo_method == "mid-p"
    assert beyond.boschloo_p == pytest.approx(stats.fisher_mid_p(side // 3, side + 1, side // 2, side))


@pytest.mark.parametrize("n", [1_000, 5_000, stats.MAX_COMPARE_TRIALS])
def test_large_groups_are_answered(n: int) -> None:
    result = stats.compare(n // 2, n, n // 2 + n // 50, n)
    assert result.boschloo_method == "mid-p"
    # At this size every test of the same hypothesis agrees closely.
    assert result.boschloo_p == pytest.approx(result.z_p, abs=0.01)
    assert result.boschloo_p <= result.fisher_p


def test_groups_beyond_the_limit_are_refused_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError, match="at most 1,000,000 trials per group"):
        stats.compare(1, stats.MAX_COMPARE_TRIALS + 1, 1, 10)
    assert main(["stats", "compare", "1/1000000000000", "1/1000000000000"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "1,000,000" in err


def test_a_vanishing_effect_is_refused_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stats", "power", "0.5", "0.5000001"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "too small" in err
