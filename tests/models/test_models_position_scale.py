"""The position family past :data:`packseq.models.position.COMPACT_ABOVE` objects: the same beta, bounded memory."""

from __future__ import annotations

import numpy as np
import pytest

from packseq.engines.synthetic import object_names, synthetic_chunk
from packseq.models import position
from packseq.models.position import PositionModel, compact_steps, fit_beta
from tests.models.test_models_baselines import planted


def test_compact_steps_give_the_beta_of_the_full_candidate_mask() -> None:
    orders = planted(200, seed=4)
    full = PositionModel().fit(orders)
    assert full.beta_ > 0.5
    got = fit_beta(*compact_steps(orders, full.positions_, 10**9))
    assert got == pytest.approx(full.beta_, rel=1e-6)  # the Newton iteration stops at a gradient tolerance


def test_past_the_limit_beta_is_fitted_on_the_first_orders_that_fit_the_cells(monkeypatch) -> None:
    orders = planted(300, seed=7)
    monkeypatch.setattr(position, "COMPACT_ABOVE", 3)
    monkeypatch.setattr(position, "BETA_CELLS", 400)
    model = PositionModel().fit(orders)
    utilities, mask, chosen = compact_steps(orders, model.positions_, 400)
    assert mask.size <= 400 and 0 < len(chosen) < sum(len(o) - 1 for o in orders)
    assert model.beta_ == fit_beta(utilities, mask, chosen)
    assert model.positions_ == PositionModel().fit(orders).positions_  # the means still use every order


def test_a_large_vocabulary_fits_and_orders_unseen_objects_in_the_middle() -> None:
    names = np.array(object_names(3000), dtype=object)
    seq, _, obj = synthetic_chunk(np.random.default_rng(2), 0, 4000, 3000)
    cuts = np.flatnonzero(np.diff(seq)) + 1
    orders = [list(s) for s in np.split(names[obj], cuts)]
    model = PositionModel().fit(orders)
    assert len(model.positions_) > position.COMPACT_ABOVE and 0 < model.beta_ < position.MAX_BETA
    objects = [*names[:39].tolist(), "never seen"]
    order = model.order(objects)
    assert sorted(order) == sorted(objects)
    assert [model.position(o) for o in order] == sorted(model.position(o) for o in objects)
