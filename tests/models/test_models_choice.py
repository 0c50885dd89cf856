"""The conditional-logit machinery under the choice families: choice rows, the fitter, the optimiser."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from packseq.errors import ModelError
from packseq.models import _choice
from packseq.models._choice import Block, Design, build_steps, fit_logit, minimise_lbfgs

ORDERS = [list("abca"), list("cb"), list("a"), list("bbac"), list("dab"), list("aaaa")]
INDEX = {o: i for i, o in enumerate("abcd")}


def naive_rows(orders, index, depth):
    """One tuple per (real choice, distinct candidate), written the obvious way."""
    start = len(index)
    rows = []
    for seq in orders:
        left = Counter(seq)
        for t, pick in enumerate(seq):
            if len(left) > 1:
                back = tuple(index[seq[t - k - 1]] if t - k - 1 >= 0 else start for k in range(depth))
                for cand in sorted(left, key=index.get):
                    rows.append((index[cand], back, left[cand], cand == pick, t / len(seq)))
            left[pick] -= 1
            if not left[pick]:
                del left[pick]
    return rows


def as_rows(steps):
    return [
        (int(o), tuple(int(x) for x in b), float(c), bool(ch), float(p))
        for o, b, c, ch, p in zip(steps.obj, steps.back, steps.count, steps.chosen, steps.progress, strict=True)
    ]


@pytest.mark.parametrize("depth", [1, 2, 3])
def test_build_steps_matches_a_naive_reading(depth):
    steps = build_steps(ORDERS, INDEX, depth=depth)
    assert as_rows(steps) == naive_rows(ORDERS, INDEX, depth)
    # each choice has exactly one chosen row, and its rows are contiguous from starts[g]
    assert np.bincount(steps.group, weights=steps.chosen).tolist() == [1.0] * steps.n_choices
    assert (steps.group[steps.starts] == np.arange(steps.n_choices)).all()
    assert (steps.last == steps.back[:, 0]).all()


def test_build_steps_in_small_batches_is_the_same(monkeypatch):
    whole = build_steps(ORDERS, INDEX, depth=2)
    monkeypatch.setattr(_choice, "BATCH_CELLS", 5)
    parts = build_steps(ORDERS, INDEX, depth=2)
    assert as_rows(parts) == as_rows(whole)
    assert parts.group.tolist() == whole.group.tolist()
    assert parts.starts.tolist() == whole.starts.tolist()


def test_build_steps_refuses_data_far_beyond_boxed(monkeypatch):
    monkeypatch.setattr(_choice, "MAX_ROWS", 10)
    with pytest.raises(ModelError, match=r"rows.*--families none"):
        build_steps(ORDERS, INDEX)


def test_gradient_of_the_fit_objective_and_recovery_of_known_utilities():
    """Orders simulated from a Plackett–Luce with known utilities: the MAP is close to them."""
    rng = np.random.default_rng(0)
    truth = np.array([2.0, 1.0, 0.0, -1.0])
    orders = []
    for _ in range(600):
        items = list(rng.choice(4, size=4, replace=False))
        seq = []
        while items:
            w = np.exp(truth[items])
            seq.append(items.pop(int(rng.choice(len(items), p=w / w.sum()))))
        orders.append(["abcd"[i] for i in seq])
    steps = build_steps(orders, INDEX)
    fitted = fit_logit(Design(blocks=[Block("u", steps.obj, 4, 0.01)]), steps)["u"]
    centred = fitted - fitted.mean()
    assert np.allclose(centred, truth - truth.mean(), atol=0.15)


def test_minimise_lbfgs_on_an_ill_conditioned_quadratic():
    scales = np.array([1.0, 10.0, 1000.0, 1e-2])
    target = np.array([1.0, -2.0, 0.5, 3.0])

    def f(x):
        r = x - target
        return float((scales * r * r).sum() / 2), scales * r

    x = minimise_lbfgs(f, np.zeros(4), gtol=1e-10)
    assert np.allclose(x, target, atol=1e-5)


def test_full_precision_prior_equals_its_diagonal_form():
    steps = build_steps(ORDERS * 5, INDEX)
    diag = fit_logit(Design(blocks=[Block("u", steps.obj, 4, 2.0)]), steps)["u"]
    full = fit_logit(Design(blocks=[Block("u", steps.obj, 4, 0.0, precision=2.0 * np.eye(4))]), steps)["u"]
    assert np.allclose(diag, full, atol=1e-5)


def test_nothing_to_learn_from():
    with pytest.raises(ModelError, match="no step with two or more"):
        steps = build_steps([["a"], ["a", "a"]], INDEX)
        fit_logit(Design(blocks=[Block("u", steps.obj, 4, 1.0)]), steps)
