"""Model files: training, round trips, validation messages, unknown families, the shipped model, and the
sequence-file readers they train from."""

from __future__ import annotations

import copy
import json
import warnings
from importlib import resources

import orjson
import pandas as pd
import pytest

from packseq import __version__
from packseq.catalogue import CATALOGUE
from packseq.errors import InputError, ModelError
from packseq.modelfile import (
    SCHEMA_VERSION,
    default_model,
    load_model,
    loads_model,
    model_to_dict,
    save_model,
)
from packseq.sequences import content_hash, read_sequences
from packseq.training import train_model

KEYS = CATALOGUE.keys
SEQS = [(KEYS[1], KEYS[2], KEYS[8]), (KEYS[1], KEYS[8]), (KEYS[2], KEYS[2], KEYS[8])] * 4


@pytest.fixture(scope="module")
def trained():
    return train_model(SEQS, min_support=0.1, source="unit")


def test_train_model_fits_the_chain_and_every_registered_family(trained):
    from packseq import models

    assert sorted(trained.families) == sorted(models.available())
    assert trained.names == "catalogue"  # every name is a canonical BoxED key
    assert trained.vocabulary == (KEYS[1], KEYS[2], KEYS[8])
    p = trained.provenance
    assert p["source"] == "unit" and p["sequences"] == 12 and p["packseq_version"] == __version__
    assert p["content_hash"] == content_hash(SEQS)
    assert p["created"].endswith("+00:00")
    assert trained.options == {"min_support": 0.1, "self_loops": True}
    assert trained.methods[:4] == ["beam", "greedy", "random", "sample"]


def test_save_and_load_round_trip(tmp_path, trained):
    path = save_model(trained, tmp_path / "m.json")
    again = load_model(path)
    assert list(again.chain.transitions()) == list(trained.chain.transitions())
    assert again.provenance == trained.provenance
    assert again.vocabulary == trained.vocabulary
    assert sorted(again.families) == sorted(trained.families)
    for kind, family in trained.families.items():
        assert again.families[kind].to_dict() == json.loads(json.dumps(family.to_dict()))
    assert model_to_dict(again) == model_to_dict(trained)
    # one transition per line keeps the file readable
    text = path.read_text()
    assert f'      ["<start>","{KEYS[1]}",' in text


def _doc(trained):
    return copy.deepcopy(orjson.loads(orjson.dumps(model_to_dict(trained))))


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.__setitem__("format", "other"), r"format: expected 'packseq-model'"),
        (lambda d: d.__setitem__("schema_version", SCHEMA_VERSION + 1), r"schema_version: the file has schema 2"),
        (lambda d: d.__setitem__("schema_version", "1"), r"schema_version: expected a positive integer"),
        (lambda d: d.pop("chain"), r"chain: missing"),
        (lambda d: d["vocabulary"].append(d["vocabulary"][0]), r"vocabulary: '003 cracker box' is listed twice"),
        (lambda d: d["vocabulary"].remove(KEYS[8]), r"chain.states\[3\]: '011 banana' is not in the vocabulary"),
        (lambda d: d.__setitem__("names", "fuzzy"), r"names: expected 'catalogue' or 'vocabulary'"),
        (lambda d: d["chain"]["transitions"][0].__setitem__(4, 2), r"chain.transitions\[0\]\[4\]: expected a number"),
        (lambda d: d.__setitem__("provenance", []), r"provenance: expected an object"),
        (lambda d: d["families"].__setitem__("position", []), r"families\['position'\]: expected an object"),
    ],
)
def test_loading_says_which_field_is_wrong(tmp_path, trained, mutate, message):
    doc = _doc(trained)
    mutate(doc)
    path = tmp_path / "bad.json"
    path.write_bytes(orjson.dumps(doc))
    with pytest.raises(ModelError, match=message) as info:
        load_model(path)
    assert str(path) in str(info.value)


def test_loading_reports_broken_json_and_missing_files(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text('{"format": ')
    with pytest.raises(ModelError, match="not valid JSON"):
        load_model(bad)
    with pytest.raises(ModelError, match="no such model file"):
        load_model(tmp_path / "absent.json")


def test_unknown_family_kind_is_skipped_with_a_warning_and_kept(tmp_path, trained):
    doc = _doc(trained)
    doc["families"]["from-the-future"] = {"kind": "from-the-future", "weights": [1, 2, 3]}
    with pytest.warns(UserWarning, match="'from-the-future' is not known"):
        model = loads_model(orjson.dumps(doc))
    assert "from-the-future" not in model.families
    assert "from-the-future" not in model.methods
    path = save_model(model, tmp_path / "again.json")
    assert orjson.loads(path.read_bytes())["families"]["from-the-future"] == {
        "kind": "from-the-future",
        "weights": [1, 2, 3],
    }


def test_family_that_refuses_to_fit_is_recorded_not_fatal(monkeypatch):
    from packseq import models
    from packseq.models.base import OrderModel

    class Picky(OrderModel):
        kind = "picky"

        def fit(self, sequences):
            raise ModelError("needs attributes=FILE")

        next_distribution = to_dict = from_dict = None  # never reached: the fit fails

    real_available, real_get = models.available, models.get
    monkeypatch.setattr(models, "available", lambda: [*real_available(), "picky"])
    monkeypatch.setattr(models, "get", lambda k: Picky if k == "picky" else real_get(k))
    with pytest.warns(UserWarning, match="'picky' not trained"):
        m = train_model(SEQS, min_support=0.1)
    assert m.provenance["families_skipped"] == {"picky": "needs attributes=FILE"}
    with pytest.raises(ModelError, match="needs attributes"):
        train_model(SEQS, families=["picky"])


def test_chain_only_training(trained):
    m = train_model(SEQS, min_support=0.1, families=[])
    assert m.families == {}
    assert list(m.chain.transitions()) == list(trained.chain.transitions())
    with pytest.raises(ModelError, match="no non-empty sequence"):
        train_model([(), ()], families=[])


def test_the_default_model_is_current_with_every_family():
    from packseq import models
    from packseq.modelfile import DEFAULT_MODEL_COMMAND, default_model_bytes

    try:
        strict = loads_model(default_model_bytes(), origin="default_model.json")
    except ModelError as exc:
        pytest.fail(f"the shipped model is stale ({exc}); retrain it: {DEFAULT_MODEL_COMMAND}")
    assert sorted(strict.families) == sorted(models.available()), f"retrain it: {DEFAULT_MODEL_COMMAND}"


def test_a_stale_family_in_the_default_model_does_not_break_the_chain(trained):
    doc = _doc(trained)
    doc["families"]["position"] = {"kind": "position", "garbage": True}
    with pytest.warns(UserWarning, match=r"family 'position' skipped"):
        model = loads_model(orjson.dumps(doc), origin="x", strict_families=False)
    assert "position" not in model.families and "position" in model.unknown_families
    with pytest.raises(ModelError, match=r"families\['position'\]"):
        loads_model(orjson.dumps(doc), origin="x")


def test_the_default_model_ships_in_the_package_and_loads():
    resource = resources.files("packseq.resources").joinpath("default_model.json")
    assert resource.is_file()
    model = load_model(None)
    assert model is default_model()  # loaded once per process
    assert model.names == "catalogue"
    assert model.provenance["source_kind"] == "boxed"
    assert model.provenance["sequences"] > 100
    assert model.options["min_support"] == 0.032
    assert set(model.chain.objects) == set(CATALOGUE.keys)


# --- sequence files ----------------------------------------------------------------------------------


def _write_all(tmp_path, seqs):
    jsonl = tmp_path / "s.jsonl"
    jsonl.write_text("\n".join(json.dumps(list(s)) for s in seqs) + "\n\n")
    rows = [
        {"sequence_id": f"q{i}", "position": 10 * j - 5, "object": o}
        for i, s in enumerate(seqs)
        for j, o in enumerate(s)
    ]
    frame = pd.DataFrame(rows).iloc[::-1]  # rows reversed, positions with gaps: the order comes from position
    csv = tmp_path / "s.csv"
    frame.to_csv(csv, index=False)
    parquet = tmp_path / "s.parquet"
    frame.to_parquet(parquet)
    return jsonl, csv, parquet


def test_every_sequence_format_reads_the_same_sequences(tmp_path):
    seqs = [("Flour", "Eggs", "Eggs"), ("Milk",), ("Eggs", "Flour")]
    for path in _write_all(tmp_path, seqs):
        source = read_sequences(path)
        assert sorted(source.sequences) == sorted(seqs), path.suffix
        assert source.kind == path.suffix[1:]
        assert content_hash(source) == content_hash(list(reversed(seqs))) or path.suffix == ".jsonl"
    assert content_hash(read_sequences(tmp_path / "s.jsonl")) == content_hash(seqs)
    # already grouped and in position order (the usual layout, read without sorting)
    sorted_csv = tmp_path / "sorted.csv"
    pd.read_csv(tmp_path / "s.csv").iloc[::-1].to_csv(sorted_csv, index=False)
    assert read_sequences(sorted_csv).sequences == [tuple(s) for s in seqs]


def test_sequence_file_errors_name_the_place(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('["a", "b"]\n{"objects": 1}\n')
    with pytest.raises(InputError, match=r"bad.jsonl: line 2: expected a JSON array"):
        read_sequences(bad)
    bad.write_text('["a"]\n[oops\n')
    with pytest.raises(InputError, match=r"line 2: not valid JSON"):
        read_sequences(bad)
    csv = tmp_path / "bad.csv"
    csv.write_text("sequence_id,position,object\n1,0,a\n1,0,b\n")
    with pytest.raises(InputError, match=r"bad.csv: line 3: sequence 1 has position 0 twice"):
        read_sequences(csv)
    csv.write_text("sequence_id,object\n1,a\n")
    with pytest.raises(InputError, match=r"missing column\(s\) position"):
        read_sequences(csv)
    csv.write_text("sequence_id,position,object\n1,x,a\n")
    with pytest.raises(InputError, match=r"line 2: column 'position' must be a number, got 'x'"):
        read_sequences(csv)
    with pytest.raises(InputError, match="unknown source type"):
        read_sequences(_touch(tmp_path / "x.txt"))
    with pytest.raises(InputError, match="no such file"):
        read_sequences(tmp_path / "nothing.jsonl")


def _touch(path):
    path.write_text("")
    return path


def test_vocabulary_models_keep_the_files_spelling(tmp_path):
    jsonl, _, _ = _write_all(tmp_path, [("Flour", "Eggs")] * 3)
    model = train_model(read_sequences(jsonl), min_support=0.1, families=[])
    assert model.names == "vocabulary"
    assert model.provenance["source"] == "s.jsonl"
    assert model.provenance["source_kind"] == "jsonl"
    assert model.vocabulary == ("Eggs", "Flour")


def test_warnings_are_not_raised_for_a_clean_model(trained):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loads_model(orjson.dumps(model_to_dict(trained)))
