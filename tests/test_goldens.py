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
    assert trained == _golden("train")


def test_evaluate_as_recorded(boxed_root, same_data):
    if not same_data:
        pytest.skip("another copy of BoxED than the goldens were recorded on")
    assert record.evaluation(boxed_root) == _golden("evaluate")
