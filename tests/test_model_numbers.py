"""Numbers checked at the edge (issue 19 §3): a model file's parameters are finite and bounded, named by their
field path, and a model that still cannot plan fails its probe before a server would bind."""

from __future__ import annotations

import copy
import json
import math
from typing import Any

import numpy as np
import orjson
import pytest

from packseq.errors import ModelError, quote
from packseq.modelfile import MAX_PARAMETER, check_numbers, default_model_bytes, loads_model
from packseq.planning.probe import probe_model


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    return orjson.loads(default_model_bytes())


def _load(doc: dict[str, Any]) -> Any:
    return loads_model(orjson.dumps(doc), origin="m.json")


@pytest.mark.parametrize(
    ("family", "field", "index", "value"),
    [
        ("attributes", "weights", 0, 1e308),
        ("attributes", "weights", 3, -1e300),
        ("plackett-luce", "utility", 2, 2e12),
        ("vmm", "base_utility", 1, 1e13),
    ],
)
def test_overflowing_parameters_are_refused_with_the_field_path(doc, family, field, index, value) -> None:
    bad = copy.deepcopy(doc)
    bad["families"][family][field][index] = value
    with pytest.raises(ModelError) as info:
        _load(bad)
    message = str(info.value)
    assert message.startswith(f"m.json: families['{family}'].{field}[{index}]: expected a finite number")
    assert f"{MAX_PARAMETER:g}" in message and "\n" not in message


def test_nested_keys_are_named(doc) -> None:
    bad = copy.deepcopy(doc)
    bad["families"]["position"]["positions"]["011 banana"] = 1e200
    with pytest.raises(ModelError, match=r"families\['position'\]\.positions\['011 banana'\]: expected a finite"):
        _load(bad)


def test_the_shipped_model_is_within_bounds(doc) -> None:
    check_numbers(doc["families"], "families")  # the bound must leave every real parameter alone
    probe_model(loads_model(default_model_bytes()), max_objects=48)


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan, 2**63, -(2**64), 1e13])
def test_check_numbers_refuses(value: float) -> None:
    with pytest.raises(ModelError, match=r"^x\.a\[1\]: expected"):
        check_numbers({"a": [0.5, value]}, "x")


def test_check_numbers_accepts_plain_values() -> None:
    check_numbers({"a": [0.5, -3, 2**63 - 1, MAX_PARAMETER, None, "text", True], "b": {"c d": 1e-300}}, "x")


def test_counts_beyond_int64_in_the_chain_are_refused(doc) -> None:
    bad = copy.deepcopy(doc)
    bad["chain"]["transitions"][0][2] = 2**70
    with pytest.raises(ModelError, match=r"chain\.transitions\[0\]\[2\]: expected a non-negative integer"):
        loads_model(json.dumps(bad).encode())  # orjson cannot write an integer beyond 64 bits


def test_unhashable_states_are_refused(doc) -> None:
    bad = copy.deepcopy(doc)
    bad["chain"]["transitions"][0][1] = [1, 2]
    with pytest.raises(ModelError, match=r"chain\.transitions\[0\]\[1\]"):
        _load(bad)


def test_probe_refuses_a_model_whose_numbers_overflow_together() -> None:
    model = loads_model(default_model_bytes())
    family = model.families["attributes"]
    # what the file check refuses, put in after loading: the probe is the second line of defence
    family.weights_ = np.full_like(family.weights_, 1e308)
    with pytest.raises(ModelError, match=r"^m: a probe plan with the default method of 24 objects fails"):
        probe_model(model, origin="m")


def test_probe_refuses_a_vocabulary_the_model_cannot_plan(doc) -> None:
    bad = copy.deepcopy(doc)
    bad["vocabulary"].append("999 nothing known")  # valid field by field; no plan of the vocabulary can work
    model = _load(bad)
    with pytest.raises(ModelError, match="a probe plan with the default method of 25 objects fails: unknown object"):
        probe_model(model, origin="m.json")
    probe_model(model, max_objects=24)  # the probe plans what a server would accept


def test_quote_is_bounded() -> None:
    nested: list[Any] = [1.0]
    for _ in range(40):
        nested = [nested] * 8
    for value in (nested, "x" * 10**6, 2**100_000, {"k": nested}, b"\x00" * 10**6):
        assert len(quote(value)) <= 80
    assert quote("short") == "'short'"
