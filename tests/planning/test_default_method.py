"""The default method, the thesis's conditions by name, and objects only an attribute file describes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from packseq.catalogue import CATALOGUE
from packseq.cli.main import main
from packseq.errors import UnknownObjectError
from packseq.modelfile import load_model
from packseq.planning.planner import Planner
from packseq.training import train_model

OBJECTS = ["cracker box", "sugar box", "bleach cleanser", "banana", "strawberry", "tomato soup can", "orange", "orange"]


@pytest.fixture(scope="module")
def default_model():
    return load_model(None)


def test_shipped_model_defaults_to_the_attribute_model(default_model) -> None:
    assert default_model.default_method == "attributes"
    assert Planner(default_model).method == "attributes"
    assert Planner(default_model).plan(OBJECTS).plan == Planner(default_model, method="attributes").plan(OBJECTS).plan


def test_a_model_without_the_attribute_family_defaults_to_beam() -> None:
    model = train_model([["a", "b", "c"], ["a", "c", "b"], ["b", "a"]], min_support=0.0, families=[])
    assert model.default_method == "beam"
    assert Planner(model).method == "beam"


@pytest.mark.parametrize(("alias", "max_length"), [("beam-3", 3), ("beam-n", None)])
def test_thesis_conditions_are_exact_whatever_max_length_says(default_model, alias, max_length) -> None:
    objects = CATALOGUE.resolve_many(OBJECTS)
    reference = Planner(default_model, method="beam", max_length=max_length).plan(objects)
    for given in (1, 7, None):
        planner = Planner(default_model, method=alias, max_length=given)
        assert (planner.method, planner.spec.decoder, planner.max_length) == (alias, "beam", max_length)
        assert planner.plan(objects) == reference
    if max_length == 3:
        assert all(len(chunk) <= 3 for chunk in reference.chunks)


def _attributes_with_watermelon(tmp_path: Path) -> Path:
    from importlib.resources import files

    data = json.loads(files("packseq.resources").joinpath("object_attributes.json").read_text())
    melon = json.loads(json.dumps(next(o for o in data["objects"] if o["name"] == "013 apple")))
    melon["name"] = "watermelon"
    melon["mass_g"] = {"value": 4000, "source": "judgement: a small watermelon"}
    melon["dimensions_mm"] = {"value": [200, 200, 250], "source": "judgement: a small watermelon"}
    melon.pop("volume_cm3", None)
    data["objects"].append(melon)
    path = tmp_path / "attributes.json"
    path.write_text(json.dumps(data))
    return path


def test_an_object_only_the_attribute_file_knows_is_planned(tmp_path: Path, boxed_root: Path, capsys) -> None:
    attributes = _attributes_with_watermelon(tmp_path)
    model_path = tmp_path / "model.json"
    assert main(["train", str(boxed_root), "-o", str(model_path), "--attributes", str(attributes)]) == 0
    capsys.readouterr()
    objects = ["watermelon", "strawberry", "bread", "cracker box"]
    assert main(["plan", *objects, "--model", str(model_path), "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert sorted(body["plan"]) == sorted(["watermelon", "012 strawberry", "101 bread", "003 cracker box"])
    assert body["unreachable"] == []
    # heavy and large: the attribute model packs it before the strawberry
    assert body["plan"].index("watermelon") < body["plan"].index("012 strawberry")
    # the chain never saw it: it is listed as unreachable, not dropped
    assert main(["plan", *objects, "--model", str(model_path), "--method", "beam-3", "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert body["unreachable"] == ["watermelon"] and body["plan"][-1] == "watermelon"
    # without the attribute file the name is still unknown
    with pytest.raises(UnknownObjectError):
        Planner(load_model(None)).plan(objects)
