"""train_model's per-family options: applied, recorded, and refused by name when unknown."""

from __future__ import annotations

import json

import pytest

from packseq.catalogue import CATALOGUE
from packseq.catalogue.attributes import default_path
from packseq.errors import ModelError
from packseq.modelfile import load_model, save_model
from packseq.training import train_model

K = list(CATALOGUE.keys)
ORDERS = [K[:4], [K[0], K[2], K[1], K[3]], [K[1], K[0], K[3]], K[2:6], [K[5], K[4], K[0]]] * 6


def test_family_options_are_applied_and_recorded(tmp_path):
    model = train_model(
        ORDERS,
        families=["plackett-luce", "vmm", "position"],
        family_options={"plackett-luce": {"l2": 7.5}, "vmm": {"depth": 1}},
    )
    assert model.families["plackett-luce"].get_params()["l2"] == 7.5
    assert model.families["plackett-luce"].options_["l2"] == 7.5
    assert model.families["vmm"].depth_ == 1
    assert model.options["family_options"] == {"plackett-luce": {"l2": 7.5}, "vmm": {"depth": 1}}
    path = tmp_path / "m.json"
    save_model(model, path)
    doc = json.loads(path.read_text())
    assert doc["options"]["family_options"]["plackett-luce"] == {"l2": 7.5}
    assert doc["families"]["plackett-luce"]["options"]["l2"] == 7.5
    again = load_model(path)
    assert again.families["vmm"].order(K[:5]) == model.families["vmm"].order(K[:5])


def test_no_options_record_nothing_extra():
    assert "family_options" not in train_model(ORDERS, families=["position"]).options


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"family_options": {"plackett-luce": {"l2_transtion": 50}}}, "unknown option 'l2_transtion'"),
        ({"family_options": {"nosuch": {"l2": 1}}}, "unknown model family 'nosuch'"),
        ({"family_options": {"vmm": {"depth": 1}}, "families": ["position"]}, "vmm family, which is not being trained"),
        ({"family_options": {"vmm": 3}}, r"family_options\['vmm'\]"),
        ({"family_options": {"plackett-luce": {"l2": -1}}}, "option 'l2' must be a positive number"),
        ({"l2": 3.0}, "unknown training option 'l2'"),
    ],
)
def test_bad_options_are_refused_by_name(kwargs, message):
    with pytest.raises(ModelError, match=message):
        train_model(ORDERS, **kwargs)


def test_a_family_given_options_is_not_skipped_silently():
    """Training every family skips one that cannot fit, but not one the caller configured."""
    with pytest.raises(ModelError, match="l2"):
        train_model(ORDERS, family_options={"attributes": {"l2": 0}})


def test_the_attributes_keyword_is_the_attribute_familys_option():
    model = train_model(ORDERS, families=["attributes"], attributes=default_path())
    assert model.families["attributes"].source_ == str(default_path())
    assert model.options["family_options"] == {"attributes": {"attributes": str(default_path())}}
    with pytest.raises(ModelError, match="attributes family, which is not being trained"):
        train_model(ORDERS, families=["position"], attributes=default_path())
