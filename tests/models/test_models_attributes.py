"""The shipped object-attribute file, its validating loader, and the attribute model on objects it never saw."""

from __future__ import annotations

import copy
import json
from collections import Counter

import numpy as np
import pytest

from packseq import models
from packseq.catalogue import CATALOGUE
from packseq.catalogue.attributes import default_path, estimate_volumes, load_attributes, parse_attributes
from packseq.errors import DataError, UnknownObjectError

YCB_MASS_G = {  # B. Calli et al., "The YCB Object and Model Set", IEEE RAM 2015, p. 43
    "002": 414, "003": 411, "004": 514, "005": 349, "006": 603, "007": 171, "008": 187, "010": 370,
    "011": 66, "012": 18, "013": 68, "014": 29, "015": 33, "016": 49, "017": 47, "018": 25,
    "021": 1131, "025": 118, "057": 41, "058": 46,
}  # fmt: skip


@pytest.fixture(scope="module")
def shipped() -> dict:
    return json.loads(default_path().read_text(encoding="utf-8"))


def test_shipped_file_describes_every_boxed_object_with_a_source_for_each_value():
    table = load_attributes()
    assert sorted(table.objects) == sorted(CATALOGUE.keys)
    for obj in table:
        assert set(obj.sources) >= {"mass_g", "dimensions_mm", "shape", "rigidity", "fragility"}
        for field, source in obj.sources.items():
            assert source.startswith(("judgement: ", "calli2015: ", "dope-bbox: ", "boxed-volume-fit: ")), (obj, field)


def test_ycb_masses_are_the_published_ones_and_the_others_are_judgements():
    table = load_attributes()
    for obj in table:
        number = CATALOGUE[obj.name].ycb
        if number in YCB_MASS_G:
            assert obj.mass_g == YCB_MASS_G[number]
            assert obj.sources["mass_g"].startswith("calli2015")
        else:  # the four objects from public model sites: no published mass
            assert obj.sources["mass_g"].startswith("judgement: ")


def test_sourced_sizes_are_the_mesh_bounding_boxes():
    table = load_attributes()
    assert table["003"].dimensions_mm == (164.0, 213.4, 71.8)
    assert table["sugar box"].dimensions_mm == (92.7, 176.3, 45.1)
    assert table["010 potted meat can"].sources["dimensions_mm"].startswith("dope-bbox")
    assert table["apple"].sources["dimensions_mm"].startswith("judgement: ")


def test_volume_is_the_fitted_asset_volume_where_given_else_the_bounding_box():
    table = load_attributes()
    cracker = table["003"]
    assert cracker.sources["volume_cm3"].startswith("boxed-volume-fit")
    assert cracker.volume == cracker.volume_cm3
    # the fit agrees with the published mesh boxes of the five objects that have one (within 15%)
    for name in ("003", "004", "005", "006", "010"):
        a, b, c = table[name].dimensions_mm
        assert table[name].volume == pytest.approx(a * b * c / 1000, rel=0.15)
    strawberry = table["strawberry"]  # the fit is too uncertain for it: the judged box is used
    assert strawberry.volume_cm3 is None
    assert strawberry.volume == pytest.approx(np.prod(strawberry.dimensions_mm) / 1000)


def test_estimate_volumes_recovers_planted_volumes():
    rng = np.random.default_rng(0)
    truth = {"a": 3000.0, "b": 1000.0, "c": 500.0, "d": 200.0}
    sets = []
    while len(sets) < 300:
        objs = [str(o) for o in rng.choice(list(truth), size=int(rng.integers(3, 12)))]
        total = sum(truth[o] for o in objs)
        if 0.7 * 12893 <= total <= 0.9 * 12893:  # the scene-generation rule, box of 12,893 cm³
            sets.append(objs)
    est = estimate_volumes(sets)
    for name in "abc":
        assert est[name][0] == pytest.approx(truth[name], rel=0.1)
    # rejection sampling ties a scene's slack to its composition, which biases the smallest object a little
    assert abs(est["d"][0] - truth["d"]) < 150
    assert all(0 < se < 60 for _, se in est.values())
    assert est["a"][0] > est["b"][0] > est["c"][0] > est["d"][0]


def test_judgements_agree_with_the_obvious_physical_ordering():
    table = load_attributes()
    assert table["bleach cleanser"].mass_g > table["strawberry"].mass_g
    assert table["strawberry"].fragility > table["tomato soup can"].fragility
    assert table["half egg carton"].fragility == max(table.fragilities)
    assert table["golf ball"].shape == table["racquetball"].shape == "ball"


def _broken(shipped: dict, edit) -> dict:
    doc = copy.deepcopy(shipped)
    edit(doc)
    return doc


@pytest.mark.parametrize(
    ("edit", "field", "expected"),
    [
        (lambda d: d["objects"][0].pop("mass_g"), "objects[0] (002 masterchef can).mass_g", "missing"),
        (lambda d: d["objects"][1]["mass_g"].update(value=-5), "objects[1] (003 cracker box).mass_g.value", "positive"),
        (lambda d: d["objects"][2]["mass_g"].update(value=True), "mass_g.value", "finite number"),
        (lambda d: d["objects"][3]["dimensions_mm"].update(value=[1, 2]), "dimensions_mm.value", "three"),
        (lambda d: d["objects"][4]["shape"].update(value="blob"), "shape.value", "declared classes"),
        (lambda d: d["objects"][5]["fragility"].update(value=7), "fragility.value", "fragility levels"),
        (lambda d: d["objects"][6]["rigidity"].update(value="soft"), "rigidity.value", "declared classes"),
        (lambda d: d["objects"][7]["mass_g"].update(source="wikipedia"), "mass_g.source", "unknown source"),
        (lambda d: d["objects"][8]["shape"].update(source="judgement:  "), "shape.source", "reason"),
        (lambda d: d["objects"][9]["shape"].pop("source"), "shape", "value"),
        (lambda d: d["objects"][10].update(name="cracker box"), "name", "second time"),
        (lambda d: d["objects"][11].update(name=""), "objects[11].name", "non-empty"),
        (lambda d: d.update(objects=[]), "objects", "non-empty list"),
        (lambda d: d.update(schema="v2"), "schema", "unsupported"),
        (lambda d: d["classes"].update(shape="box"), "classes.shape", "list"),
        (lambda d: d["classes"].update(fragility={"low": "x"}), "classes.fragility", "integers"),
        (lambda d: d["objects"][0].update(volume_cm3={"value": 0, "source": "judgement: x"}), "volume_cm3", "positive"),
    ],
)
def test_validation_errors_name_the_file_and_field(shipped, edit, field, expected):
    with pytest.raises(DataError, match=expected) as info:
        parse_attributes(_broken(shipped, edit), path="attrs.json")
    assert field in str(info.value)
    assert "attrs.json" in str(info.value)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(DataError, match="cannot read"):
        load_attributes(tmp_path / "absent.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"objects": [', encoding="utf-8")
    with pytest.raises(DataError, match=r"bad\.json.*not valid JSON"):
        load_attributes(bad)
    bad.write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(DataError, match="expected a JSON object"):
        load_attributes(bad)


def test_names_resolve_through_the_catalogue_and_others_are_kept_exactly(shipped):
    doc = copy.deepcopy(shipped)
    doc["objects"][1]["name"] = "Cracker Box"  # stored under its canonical key
    doc["objects"].append({**copy.deepcopy(doc["objects"][0]), "name": "Watermelon"})
    table = parse_attributes(doc)
    assert "003 cracker box" in table.objects
    assert "Watermelon" in table.objects and "watermelon" not in table
    assert table["003"].name == "003 cracker box"
    with pytest.raises(UnknownObjectError, match="Watermelo"):
        table["Watermelo"]


def extended_file(tmp_path, shipped) -> str:
    """The shipped file plus two objects BoxED never had: a heavy robust one and a light fragile one."""
    doc = copy.deepcopy(shipped)
    doc["objects"] += [
        {
            "name": "watermelon",
            "mass_g": {"value": 3000, "source": "judgement: a test object"},
            "dimensions_mm": {"value": [250, 250, 250], "source": "judgement: a test object"},
            "shape": {"value": "round fruit", "source": "judgement: a test object"},
            "rigidity": {"value": "rigid", "source": "judgement: a test object"},
            "fragility": {"value": 0, "source": "judgement: a test object"},
        },
        {
            "name": "raspberries",
            "mass_g": {"value": 10, "source": "judgement: a test object"},
            "dimensions_mm": {"value": [20, 20, 20], "source": "judgement: a test object"},
            "shape": {"value": "round fruit", "source": "judgement: a test object"},
            "rigidity": {"value": "deformable", "source": "judgement: a test object"},
            "fragility": {"value": 3, "source": "judgement: a test object"},
        },
    ]
    path = tmp_path / "attributes.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    return str(path)


def heavy_first_orders(n: int = 120, seed: int = 0) -> list[list[str]]:
    """Orders of BoxED objects sorted by mass (heaviest first) with a little noise."""
    table = load_attributes()
    keys = list(CATALOGUE.keys)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        objs = list(rng.choice(keys, size=int(rng.integers(6, 12)), replace=False))
        noisy = {o: np.log(table[o].mass_g) + rng.normal(0, 0.3) for o in objs}
        out.append(sorted(objs, key=lambda o: -noisy[o]))
    return out


def test_places_objects_it_never_saw_by_their_attributes(tmp_path, shipped):
    path = extended_file(tmp_path, shipped)
    model = models.get("attributes")(attributes=path).fit(heavy_first_orders())
    assert model.knows("watermelon") and model.knows("cracker box") and not model.knows("durian")
    objs = ["013 apple", "raspberries", "004 sugar box", "watermelon", "014 lemon", "raspberries"]
    order = model.order(objs)
    assert Counter(order) == Counter(objs)
    assert order[0] == "watermelon"
    assert order[-2:] == ["raspberries", "raspberries"]
    assert model.utility("watermelon") > model.utility("021 bleach cleanser") > model.utility("raspberries")
    dist = model.next_distribution(["004 sugar box"], objs)
    assert max(dist, key=dist.get) == "watermelon"
    # the stored model needs no attribute file to place them
    again = models.get("attributes").from_dict(json.loads(json.dumps(model.to_dict())))
    assert again.order(objs) == order
    with pytest.raises(UnknownObjectError, match="durian"):
        model.order(["durian", "013 apple"])


def test_leaving_an_object_out_of_training_still_places_it_sensibly():
    """Trained without the bleach bottle (the heaviest object), the model still packs it first."""
    orders = [[o for o in seq if o != "021 bleach cleanser"] for seq in heavy_first_orders(seed=1)]
    model = models.get("attributes")().fit(orders)
    assert "021 bleach cleanser" not in model.trained_
    objs = ["012 strawberry", "002 masterchef can", "021 bleach cleanser", "025 mug", "011 banana"]
    assert model.order(objs)[0] == "021 bleach cleanser"


def test_names_are_returned_as_given():
    model = models.get("attributes")().fit(heavy_first_orders(40))
    objs = ["strawberry", "Bleach Cleanser", "003"]
    assert model.order(objs) == ["Bleach Cleanser", "003", "strawberry"]
    assert set(model.next_distribution(["003"], objs)) == set(objs)


def test_a_model_fitted_with_other_features_still_loads_and_predicts_as_fitted():
    """Model files keep their feature list: one with rigidity indicators (an earlier design) loads unchanged."""
    model = models.get("attributes")().fit(heavy_first_orders(40))
    data = json.loads(json.dumps(model.to_dict()))
    data["features"] += ["rigidity=rigid"]
    for key, extra in (("center", 0.0), ("scale", 1.0), ("weights", 0.0), ("slope_weights", 0.0)):
        data[key] += [extra]
    again = models.get("attributes").from_dict(data)
    objs = ["013 apple", "021 bleach cleanser", "101 bread", "058 golf ball", "003"]
    assert again.order(objs) == model.order(objs)
    data["weights"][-1] = 30.0  # now the rigid objects (bleach, golf ball) jump ahead
    order = models.get("attributes").from_dict(data).order(objs)
    assert order[:2] == ["021 bleach cleanser", "058 golf ball"]
