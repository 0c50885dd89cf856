"""The Turing test (issue 13): its AUC, features and τ profile are what they claim, on synthetic and real data."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sklearn")

from packseq.errors import InputError
from packseq.evaluation import api
from packseq.evaluation.splits import grouped_folds
from packseq.evaluation.turing import (
    evaluate_turing,
    order_features,
    resolve_turing_methods,
    weighted_auc,
)
from tests.fixtures.factories import write_dataset


def test_weighted_auc_is_sklearns_auc_and_weights_are_copies() -> None:
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(0)
    scores = np.round(rng.random(60), 1)  # many ties
    labels = rng.integers(0, 2, 60)
    assert weighted_auc(scores, labels, np.ones((1, 60)))[0] == pytest.approx(roc_auc_score(labels, scores))
    weights = rng.integers(0, 3, 60).astype(float)
    repeated = np.repeat(np.arange(60), weights.astype(int))
    expected = roc_auc_score(labels[repeated], scores[repeated])
    assert weighted_auc(scores, labels, weights[None, :])[0] == pytest.approx(expected)


def test_order_features_describe_the_order() -> None:
    vocabulary = ["a", "b", "c", "d"]
    x = order_features(["b", "a", "b", "c"], vocabulary)
    position, precedence, first, last = x[:4], x[4:10], x[10:14], x[14:]
    assert position[0] == pytest.approx(1 / 3) and position[1] == pytest.approx(1 / 3)  # b at 0 and 2/3
    assert position[2] == 1.0 and np.isnan(position[3])
    # pairs (a,b) (a,c) (a,d) (b,c) (b,d) (c,d): a before one of b's two copies -> 1/2 - 1/2 = 0
    assert precedence[0] == pytest.approx(0.0) and precedence[1] == pytest.approx(0.5)
    assert np.isnan(precedence[2]) and precedence[3] == pytest.approx(0.5)
    assert first.tolist() == [0, 1, 0, 0] and last.tolist() == [0, 0, 1, 0]


def test_method_names() -> None:
    assert resolve_turing_methods("Position-Sample,beam") == ["position-sample", "beam-3"]
    with pytest.raises(InputError, match="random-sample"):
        resolve_turing_methods("random-sample")
    with pytest.raises(InputError, match="unknown method"):
        resolve_turing_methods("nonsense-sample")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    root = write_dataset(tmp_path_factory.mktemp("turing") / "ds", participants=6, scenes_per_participant=4, seed=5)
    return api.load_scenes(root)


def test_a_synthetic_run_reports_every_figure(small) -> None:
    folds = grouped_folds(small, 3)
    result = evaluate_turing(folds, ["position", "position-sample", "random"], seed=1)
    doc = result.to_json()
    assert set(doc["methods"]) == {"position", "position-sample", "random"}
    for name, figures in doc["methods"].items():
        lo, hi = figures["auc"]["ci95"]
        assert 0.0 <= lo <= figures["auc"]["mean"] <= hi <= 1.0, name
        assert 0.0 < figures["p_value"] <= 1.0
        assert figures["roc"]["fpr"][0] == 0.0 and figures["roc"]["tpr"][-1] == 1.0
        assert sum(figures["histogram"]) == pytest.approx(1.0, abs=1e-3)
    assert doc["methods"]["position"]["temperature"] is None
    assert doc["methods"]["position-sample"]["temperature"] > 0
    again = evaluate_turing(folds, ["position-sample"], seed=1).to_json()["methods"]["position-sample"]
    assert again["auc"] == doc["methods"]["position-sample"]["auc"]  # seeded: reproducible


def test_bad_input_is_refused(small) -> None:
    with pytest.raises(InputError, match="at least 2 folds of at least 4 scenes"):
        evaluate_turing(grouped_folds(small[:6], 2), ["position"])
    with pytest.raises(InputError, match="temperature"):
        evaluate_turing(grouped_folds(small, 3), ["position-sample"], temperature=0)


@pytest.mark.realdata
def test_on_boxed_sampling_fools_the_judge_more_than_the_most_probable_order(boxed_root) -> None:
    """Position's one fixed order per object set is found out; sampling attributes is far harder to tell."""
    folds = grouped_folds(api.load_scenes(boxed_root), 5)
    doc = evaluate_turing(folds, ["position", "attributes-sample"], judges=("boosting",)).to_json()
    fixed, drawn = doc["methods"]["position"], doc["methods"]["attributes-sample"]
    assert fixed["auc"]["ci95"][0] > drawn["auc"]["ci95"][1]
    assert fixed["p_value"] < 0.01
    people = doc["people"]["profile"]["mean"]
    assert fixed["profile"]["mean"] > people  # more typical than any person
    assert abs(drawn["profile"]["mean"] - people) < abs(fixed["profile"]["mean"] - people)


def test_the_figure_and_the_report_show_every_method(small, tmp_path) -> None:
    pytest.importorskip("matplotlib")
    from packseq.plots.turing import TuringDisplay
    from packseq.report.turing import turing_markdown

    result = evaluate_turing(grouped_folds(small, 3), ["position", "vmm-sample"], judges=("logistic",))
    display = TuringDisplay.from_evaluation(result).plot()
    assert len(display.axes_) == 2
    labels = [line.get_label() for line in display.ax_.get_lines()]
    assert any(label.startswith("vmm-sample") for label in labels) and any("position" in x for x in labels)
    assert display.save(tmp_path / "t.png").stat().st_size > 0
    text = turing_markdown(result)
    assert "| vmm-sample |" in text and "| people |" in text
    with pytest.raises(InputError, match="evaluate --turing"):
        TuringDisplay.from_json({"methods": {"x": {}}})
