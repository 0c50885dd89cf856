"""``packseq model diff`` on real model files: a model against itself, and the thesis preset against the default."""

from __future__ import annotations

import json

import pytest

from packseq.cli.main import main
from packseq.modelfile import load_model

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def models(boxed_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("diff")
    thesis, cleaned = out / "thesis.json", out / "cleaned.json"
    assert main(["train", str(boxed_root), "--preset", "thesis", "--families", "none", "-o", str(thesis)]) == 0
    assert main(["train", str(boxed_root), "--families", "none", "-o", str(cleaned)]) == 0
    return thesis, cleaned


def test_a_model_against_itself_agrees_everywhere(models, boxed_root, capsys):
    thesis, _ = models
    capsys.readouterr()
    assert main(["model", "diff", str(thesis), str(thesis), "--dataset", str(boxed_root), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    n = load_model(thesis).chain.n_transitions
    assert doc["transitions"] == {"both": n, "only_a": 0, "only_b": 0, "correlation": 1.0, "max_abs_dp": 0.0}
    assert doc["plans"]["identical"] == doc["plans"]["object_sets"] > 0


def test_the_thesis_preset_differs_from_the_cleaned_chain_as_counted(models, capsys):
    thesis, cleaned = models
    capsys.readouterr()
    assert main(["model", "diff", str(thesis), str(cleaned), "--sets", "50", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    t = doc["transitions"]
    a, b = load_model(thesis).chain, load_model(cleaned).chain
    assert t["both"] + t["only_a"] == a.n_transitions and t["both"] + t["only_b"] == b.n_transitions
    assert t["only_b"] > 0  # the direction filter removes two-way pairs the cleaned chain keeps
    pairs = {(s, d) for s, d, *_ in a.transitions()}
    assert not any((d, s) in pairs for s, d in pairs if s != d and s != "<start>")  # no two-way pair at R = 2
    assert doc["plans"]["object_sets"] == 50 and 0 <= doc["plans"]["identical"] <= 50
