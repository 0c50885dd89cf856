"""Order metrics against hand-computed cases (copies and ties included) and against scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import kendalltau

from packseq.errors import InputError
from packseq.evaluation import metrics
from packseq.evaluation.bootstrap import bootstrap_indices, summarise


def test_tau_identical_reversed_and_one_swap():
    assert metrics.kendall_tau(list("abcd"), list("abcd")) == 1.0
    assert metrics.kendall_tau(list("dcba"), list("abcd")) == -1.0
    # a c b vs a b c: pairs ab, ac concordant, bc discordant -> (2 - 1) / 3
    assert metrics.kendall_tau(list("acb"), list("abc")) == pytest.approx(1 / 3)


def test_copies_sit_at_their_mean_position():
    # actual a a b c: a at 0.5; predicted a b c a: a at 1.5 (after b at 1), so pair (a, b) is discordant
    assert metrics.type_positions(list("abca"), ["a", "b", "c"]).tolist() == [1.5, 1.0, 2.0]
    # pairs: ab discordant, ac concordant, bc concordant -> 1/3
    assert metrics.kendall_tau(list("abca"), list("aabc")) == pytest.approx(1 / 3)
    # the order among copies never matters
    assert metrics.kendall_tau(list("aabbc"), list("aabbc")) == 1.0


def test_tau_b_with_a_tie_in_the_prediction():
    # actual a a b c d: a .5, b 2, c 3, d 4. predicted b a d a c: b 0, a 2, d 2, c 4 -> a and d tied.
    # pairs ab -1, ac +1, ad 0 (tie), bc +1, bd +1, cd -1: S = 1; untied pairs 5 (pred) and 6 (actual)
    predicted, actual = list("badac"), list("aabcd")
    assert metrics.kendall_tau(predicted, actual) == pytest.approx(1 / math.sqrt(30))
    # tau-a would divide by all 6 pairs: 1/6. Cross-check tau-b with scipy on the type positions.
    types = ["a", "b", "c", "d"]
    expected = kendalltau(metrics.type_positions(predicted, types), metrics.type_positions(actual, types)).statistic
    assert metrics.kendall_tau(predicted, actual) == pytest.approx(expected)


def test_tau_undefined_or_zero_when_everything_is_tied():
    # actual a b b a: a and b both at 1.5, no order to agree with -> NaN (left out of means)
    assert math.isnan(metrics.kendall_tau(list("abab"), list("abba")))
    # prediction a b b a is fully tied but the actual order is not -> 0 (no order expressed)
    assert metrics.kendall_tau(list("abba"), list("aabb")) == 0.0
    assert math.isnan(metrics.kendall_tau(["a", "a"], ["a", "a"]))


def test_footrule_hand_computed():
    assert metrics.footrule(list("abcd"), list("abcd")) == 1.0
    # a reversal is the largest footrule: sim 0 for k = 3 (F = 4 = floor(9/2)) and k = 4 (F = 8)
    assert metrics.footrule(list("cba"), list("abc")) == 0.0
    assert metrics.footrule(list("dcba"), list("abcd")) == 0.0
    # one adjacent swap of 4: F = 2, max 8
    assert metrics.footrule(list("bacd"), list("abcd")) == pytest.approx(1 - 2 / 8)
    # the tie case above: ranks a 2.5, b 1, c 4, d 2.5 vs 1, 2, 3, 4 -> F = 1.5 + 1 + 1 + 1.5 = 5
    assert metrics.footrule(list("badac"), list("aabcd")) == pytest.approx(1 - 5 / 8)
    # a a b vs a b a: predicted a, b both at 1 -> ranks 1.5, 1.5 vs 1, 2 -> F = 1 of max 2
    assert metrics.footrule(list("aba"), list("aab")) == pytest.approx(0.5)
    assert math.isnan(metrics.footrule(["a", "a"], ["a", "a"]))


def test_first_object_and_normalised_position():
    assert metrics.first_object(list("ab"), list("ab")) == 1.0
    assert metrics.first_object(list("ba"), list("ab")) == 0.0
    assert metrics.normalised_position(list("abac"), "a") == pytest.approx((0 + 2) / 2 / 3)
    assert metrics.normalised_position(list("abac"), "c") == 1.0
    assert math.isnan(metrics.normalised_position(["a"], "a"))
    with pytest.raises(InputError, match="'z'"):
        metrics.normalised_position(list("ab"), "z")


def test_orders_must_be_the_same_multiset():
    with pytest.raises(InputError, match="missing"):
        metrics.kendall_tau(list("ab"), list("abb"))
    with pytest.raises(InputError, match="extra"):
        metrics.footrule(list("abc"), list("abb"))


def test_step_scores():
    assert metrics.step_scores("b", ["a", "b", "c", "d"], {"a": 0.5, "b": 0.25, "c": 0.125, "d": 0.125}) == (
        0.0,
        1.0,
        pytest.approx(math.log(4)),
    )
    assert metrics.step_scores("d", ["a", "b", "c", "d"], None) == (0.0, 0.0, None)
    # a zero probability is floored, not infinite
    assert metrics.step_scores("a", ["b", "a"], {"b": 1.0})[2] == pytest.approx(-math.log(metrics.PROBABILITY_FLOOR))


orders = st.lists(st.sampled_from("abcdef"), min_size=2, max_size=12)


@settings(max_examples=200, deadline=None)
@given(orders, st.randoms(use_true_random=False))
def test_properties_of_tau_and_footrule(actual, rnd):
    predicted = list(actual)
    rnd.shuffle(predicted)
    tau = metrics.kendall_tau(predicted, actual)
    sim = metrics.footrule(predicted, actual)
    types = sorted(set(actual))
    pred_pos, act_pos = metrics.type_positions(predicted, types), metrics.type_positions(actual, types)
    if len(types) < 2 or len(set(act_pos.tolist())) == 1:
        assert math.isnan(tau)
    else:
        assert -1.0 <= tau <= 1.0
        # reversing the prediction negates tau (positions map to n - 1 - p)
        assert metrics.kendall_tau(predicted[::-1], actual) == pytest.approx(-tau)
        assert metrics.kendall_tau(actual, actual) == 1.0
        if len(set(pred_pos.tolist())) > 1:
            assert tau == pytest.approx(kendalltau(pred_pos, act_pos).statistic)
    if len(types) >= 2:
        assert 0.0 <= sim <= 1.0 + 1e-12
        assert metrics.footrule(actual, actual) == 1.0


def test_bootstrap_interval_contains_mean_and_ignores_nan():
    values = np.array([0.0, 1.0, np.nan, 1.0, 0.5, 0.25, 0.75, 1.0])
    iv = summarise(values, bootstrap_indices(len(values), seed=3))
    assert iv.mean == pytest.approx(np.nanmean(values))
    assert iv.lo <= iv.mean <= iv.hi
    assert 0.0 <= iv.lo < iv.hi <= 1.0
    # the same seed gives the same interval; a constant gives a zero-width one
    assert summarise(values, bootstrap_indices(len(values), seed=3)) == iv
    flat = summarise(np.full(10, 0.3), bootstrap_indices(10, seed=0))
    assert flat.lo == flat.hi == pytest.approx(0.3)
    assert summarise(np.full(4, np.nan), bootstrap_indices(4)).mean is None


def test_cluster_bootstrap_resamples_whole_sessions():
    from packseq.evaluation.bootstrap import cluster_weights

    groups = ["p1"] * 3 + ["p2"] * 3 + ["p3"] * 2
    w = cluster_weights(groups, resamples=500, seed=1)
    assert w.shape == (500, 8)
    assert (w[:, 0] == w[:, 1]).all() and (w[:, 1] == w[:, 2]).all() and (w[:, 6] == w[:, 7]).all()
    assert (w[:, [0, 3, 6]].sum(axis=1) == 3).all()  # three sessions drawn per resample
    assert not (w[:, 0] == w[:, 3]).all()


def test_correlated_sessions_widen_the_interval():
    from packseq.evaluation.bootstrap import cluster_weights

    rng = np.random.default_rng(0)
    session_effect = np.repeat(rng.normal(0, 1, 30), 3)  # three scenes per session share the person's habit
    values = session_effect + rng.normal(0, 0.1, 90)
    groups = np.repeat(np.arange(30), 3).tolist()
    by_scene = summarise(values, bootstrap_indices(90, seed=0))
    by_session = summarise(values, cluster_weights(groups, seed=0))
    assert by_session.mean == by_scene.mean
    assert (by_session.hi - by_session.lo) > 1.3 * (by_scene.hi - by_scene.lo)
    singletons = summarise(values, cluster_weights(list(range(90)), seed=0))
    assert abs((singletons.hi - singletons.lo) - (by_scene.hi - by_scene.lo)) < 0.25 * (by_scene.hi - by_scene.lo)
