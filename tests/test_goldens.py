"""Behaviour pinned across refactors: every method's plan of every scene, evaluate, stats and train outputs.

The goldens were recorded by ``tests/goldens/record.py`` before issue 11's reorganisation; update them only
where an issue changes behaviour on purpose, and say so in the commit. Scenes of the recorded copy that a
dataset lacks are skipped, scenes it has beyond them are not checked; the evaluation and the trained model
are compared only on the very data they were recorded on (same content hash)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

HERE = Path(__file__).parent / "goldens"
_spec = importlib.util.spec_from_file_location("packseq_goldens_record", HERE / "record.py")
assert _spec and _spec.loader
record = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(record)

pytestmark = [pytest.mark.realdata, pytest.mark.slow]


def _golden(name: str) -> dict:
    return json.loads((HERE / f"{name}.json").read_text())


@pytest.fixture(scope="module")
def trained(boxed_root, tmp_path_factory):
    return record.trained(boxed_root, tmp_path_factory.mktemp("golden"))


@pytest.fixture(scope="module")
def same_data(trained):
    return trained["content_hash"] == _golden("train")["content_hash"]


@pytest.mark.parametrize("verb", ["plan", "predict"])
def test_every_method_plans_every_scene_as_recorded(boxed_root, verb):
    golden = _golden(verb)
    now = record.plans(boxed_root, verb)
    common = sorted(set(golden) & set(now))
    assert len(common) >= len(record.PLAN_METHODS), "no recorded scene found in this dataset"
    changed = [key for key in common if golden[key] != now[key]]
    assert not changed, f"{len(changed)} of {len(common)} answers changed, e.g. {changed[:5]}"


def test_stats_compare_as_recorded():
    assert record.stats() == _golden("stats")


def test_train_writes_the_recorded_model(trained, same_data):
    if not same_data:
        pytest.skip("another copy of BoxED than the goldens were recorded on")
    golden = _golden("train")
    assert trained["content_hash"] == golden["content_hash"]
    assert trained["digest"] == golden["digest"], "the chain, names, vocabulary or options changed"
    shipped = json.loads((Path(__file__).parents[1] / "src/packseq/resources/default_model.json").read_text())
    # a temperature is the best of a grid 3.5% apart: a near tie may move it by one step
    assert _close(trained["fitted"]["temperatures"], shipped["temperatures"], "temperatures", rel=0.04)
    assert _close(trained["fitted"]["families"], shipped["families"], "families", rel=1e-4, abs=1e-6), (
        "train fits other parameters than the shipped model has: if on purpose, run `packseq train "
        "../shared/boxed/Dataset -o src/packseq/resources/default_model.json`"
    )


def test_evaluate_as_recorded(boxed_root, same_data):
    if not same_data:
        pytest.skip("another copy of BoxED than the goldens were recorded on")
    assert _close(record.evaluation(boxed_root), _golden("evaluate"))


def _close(now: object, golden: object, path: str = "", *, rel: float = 0.0, abs: float = 1e-3) -> bool:
    """Equal, floats within the tolerance (fitted numbers move in the sixth digit with the numpy/scipy
    release; refitted per fold, the evaluation's means move in the fourth)."""
    if isinstance(golden, dict):
        assert isinstance(now, dict) and now.keys() == golden.keys(), f"{path}: keys changed"
        return all(_close(now[k], v, f"{path}.{k}", rel=rel, abs=abs) for k, v in golden.items())
    if isinstance(golden, list):
        assert isinstance(now, list) and len(now) == len(golden), f"{path}: length changed"
        pairs = enumerate(zip(now, golden, strict=True))
        return all(_close(a, b, f"{path}[{i}]", rel=rel, abs=abs) for i, (a, b) in pairs)
    if isinstance(golden, float):
        assert now == pytest.approx(golden, rel=rel, abs=abs), f"{path}: {now} != {golden}"
        return True
    assert now == golden, f"{path}: {now!r} != {golden!r}"
    return True
