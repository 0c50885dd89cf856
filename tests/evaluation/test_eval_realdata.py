"""The evaluation on the real BoxED data: behaviour, not copied numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

from packseq.data import Dataset
from packseq.evaluation import evaluate, evaluate_unseen, grouped_folds, scenes_from_dataset

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def scenes(boxed_root: Path):
    return scenes_from_dataset(Dataset.open(boxed_root))


def test_two_fold_evaluation_behaves(scenes) -> None:
    folds = grouped_folds(scenes, 2, seed=0)
    for f in folds:  # no participant session on both sides
        assert {s.group for s in f.train}.isdisjoint({s.group for s in f.test})
    result = evaluate(folds, ["random", "position", "beam-n", "beam-3"], seed=0)
    assert len(result.scenes) == len(scenes)
    s = result.summary
    for name, figures in s.items():
        for metric, iv in figures.items():
            assert iv.lo <= iv.mean <= iv.hi, (name, metric)
            if metric in ("footrule", "first_object", "next_top1", "next_top3"):
                assert iv.lo >= 0.0 and iv.hi <= 1.0
            elif metric == "kendall_tau":
                assert iv.lo >= -1.0 and iv.hi <= 1.0
            else:
                assert iv.mean > 0.0
    # the thesis's chain and the position prior are clearly better than chance, with non-overlapping intervals
    for name in ("position", "beam-3"):
        assert s[name]["kendall_tau"].lo > s["random"]["kendall_tau"].hi + 0.2, name
        assert s[name]["next_top1"].lo > s["random"]["next_top1"].hi, name
        assert s[name]["nll"].hi < s["random"]["nll"].lo, name
    # the thesis's own finding: limiting each prediction to 3 objects orders better than Beam-N
    assert s["beam-3"]["kendall_tau"].mean > s["beam-n"]["kendall_tau"].mean


def test_unseen_objects_on_real_data(scenes) -> None:
    folds = grouped_folds(scenes, 2, seed=1)
    result = evaluate_unseen(folds, ["random", "position"], seed=1)
    overall = result.overall()
    # an object never seen still gets a middle position from the prior, which beats a random slot
    assert overall["position"]["position_mae"].hi < overall["random"]["position_mae"].lo
    assert overall["position"]["kendall_tau"].lo > 0.3
    assert set(result.objects) == {o for s in scenes for o in s.order}
