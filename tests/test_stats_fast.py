"""packseq.stats without statsmodels: the closed formulas match statsmodels, and statsmodels is never imported.

statsmodels (with pandas) took most of a second to import on every ``stats compare`` and ``study report``.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from statsmodels.stats.multitest import multipletests
from statsmodels.stats.power import NormalIndPower
from statsmodels.stats.proportion import proportions_ztest

from packseq import stats

SM_ALTERNATIVE = {"two-sided": "two-sided", "greater": "larger", "less": "smaller"}


@pytest.mark.parametrize("alternative", stats.ALTERNATIVES)
@pytest.mark.parametrize("alpha", [0.05, 0.01, 0.2])
@pytest.mark.parametrize("h", [-2.5, -0.86, -0.1, 0.0, 0.05, 0.4, 0.86, 3.1])
@pytest.mark.parametrize(("n1", "n2"), [(1, 1), (17, 16), (5, 40), (300, 7)])
def test_power_matches_normal_ind_power(alternative: str, alpha: float, h: float, n1: int, n2: int) -> None:
    expected = NormalIndPower().power(h, nobs1=n1, alpha=alpha, ratio=n2 / n1, alternative=SM_ALTERNATIVE[alternative])
    assert stats.power(h, n1, n2, alpha=alpha, alternative=alternative) == pytest.approx(expected, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("alternative", stats.ALTERNATIVES)
@pytest.mark.parametrize("counts", [(15, 17, 8, 16), (100, 100, 0, 100), (0, 50, 40, 50), (1, 2, 1, 3), (9, 9, 8, 9)])
def test_z_test_matches_proportions_ztest(counts: tuple[int, int, int, int], alternative: str) -> None:
    k1, n1, k2, n2 = counts
    z, p = proportions_ztest([k1, k2], [n1, n2], alternative=SM_ALTERNATIVE[alternative])
    result = stats.compare(k1, n1, k2, n2, alternative=alternative)
    assert result.z == pytest.approx(z, rel=1e-12)
    assert result.z_p == pytest.approx(p, rel=1e-9, abs=1e-300)  # far tails too: 100/100 vs 0/100 is ~1e-44


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(min_value=0.0, max_value=1.0), min_size=1, max_size=8))
def test_holm_matches_multipletests(pvalues: list[float]) -> None:
    expected = multipletests(pvalues, method="holm")[1]
    assert stats.holm(pvalues) == pytest.approx(list(expected), abs=1e-15)


def test_compare_and_the_report_never_import_statsmodels() -> None:
    code = (
        "import sys\n"
        "from packseq.cli.main import app\n"
        "assert 'scipy.stats' not in sys.modules, 'the CLI imports scipy.stats at start-up'\n"
        "from packseq import stats\n"
        "from packseq.study.report import report_from_counts\n"
        "stats.compare(15, 17, 8, 16, alternative='greater')\n"
        "stats.n_per_group(0.86)\n"
        "report_from_counts({'a': {'human': 15, 'computer': 2}, 'b': {'human': 8, 'computer': 8},"
        " 'c': {'human': 3, 'computer': 9}})\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] in ('statsmodels', 'pandas'))\n"
        "assert not loaded, loaded[:5]\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
