"""PlanOptions and the method registry are the one declaration of every planning option and method name.

The last tests fail if the CLI, the service's request schema or the client re-declares a default or a bound.
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import pytest
import typer

from packseq.errors import InputError
from packseq.planning.options import (
    CHAIN_METHOD_NAMES,
    DEFAULT_MAX_LENGTH,
    FROM_OPTIONS,
    PlanOptions,
    canonical_method,
    get_method,
    methods_for,
)
from packseq.planning.planner import Planner
from tests.fixtures.server_support import OBJECTS, make_model


@pytest.fixture(scope="module")
def model():
    return make_model()


# --- validation, per field ---------------------------------------------------------------------------------

BAD = {
    "beam_width": [0, -1, 65, 2**70, True, 2.0, "5", math.nan, None],
    "max_length": [-1, 10_001, 2**70, False, 3.0, "3", math.inf],
    "seed": [-1, 2**63, 2**200, True, 1.5, "7"],
    "temperature": [0, -1.0, math.nan, math.inf, -math.inf, 1e30, 100.5, True, "1"],
    "sample": [1, 0, "yes", None],
    "stack_height": [0, -0.1, math.nan, math.inf, 1e30, 5.01, False, "0.8", None],
    "method": ["", "   ", 3, True],
}


@pytest.mark.parametrize(("name", "value"), [(n, v) for n, values in BAD.items() for v in values])
def test_a_bad_value_is_refused_naming_its_field(name, value):
    with pytest.raises(InputError) as info:
        PlanOptions(**{name: value})
    assert str(info.value).startswith(name.split("_")[0]), str(info.value)
    assert name in str(info.value)


def test_good_values_are_normalised():
    options = PlanOptions(method="  Beam-3 ", beam_width=64, max_length=0, seed=2**63 - 1, temperature=100)
    assert options.method == "beam-3" and options.max_length is None and options.temperature == 100.0
    assert isinstance(options.temperature, float)
    assert PlanOptions(max_length=10_000).max_length == 10_000
    assert hash(PlanOptions(max_length=0)) == hash(PlanOptions(max_length=None))  # one option set, one cache key


def test_from_mapping_names_the_place_and_the_key():
    assert PlanOptions.from_mapping({"beam_width": 2}) == PlanOptions(beam_width=2)
    with pytest.raises(InputError, match=r"line 4: unknown option 'beamwidth'"):
        PlanOptions.from_mapping({"beamwidth": 2}, where="line 4")


# --- the registry ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("spelling", ["Beam-3", "BEAM-3", " beam-3 ", "beam3", "Beam_3"])
def test_method_names_are_case_insensitive(model, spelling):
    assert canonical_method(spelling) == "beam-3"
    assert Planner(model, method=spelling).plan(OBJECTS) == Planner(model, method="beam-3").plan(OBJECTS)


def test_unknown_method_lists_the_known_ones(model):
    with pytest.raises(InputError, match=r"unknown method 'nope'; expected one of beam, greedy"):
        Planner(model, method="nope")


def test_beam_means_beam_3_in_plan_and_in_evaluate(model):
    from packseq.evaluation.methods import resolve_methods

    assert get_method("beam").chunk_length(PlanOptions()) == DEFAULT_MAX_LENGTH == 3
    assert Planner(model, method="beam").plan(OBJECTS) == Planner(model, method="beam-3").plan(OBJECTS)
    assert resolve_methods("beam") == resolve_methods("Beam-3") == ["beam-3"]
    assert get_method("beam-n").chunk_length(PlanOptions()) is None


def test_registry_determinism_holds_for_every_method(model):
    """What the registry says (and so what the service caches) is what planning does, for every family."""
    many = OBJECTS * 3
    assert set(model.families) <= set(methods_for(model))
    for name in methods_for(model):
        spec = get_method(name, model.families)
        unseeded = PlanOptions(method=name)
        if spec.is_deterministic(unseeded):
            answers = {tuple(Planner(model, unseeded).plan(many).plan) for _ in range(3)}
            assert len(answers) == 1, name
        seeded = unseeded.replace(seed=11)
        assert spec.is_deterministic(seeded)
        assert Planner(model, seeded).plan(many) == Planner(model, seeded).plan(many), name
    assert not get_method("random").is_deterministic(PlanOptions())
    assert not get_method("sample").is_deterministic(PlanOptions())
    assert all(get_method(m).max_length is FROM_OPTIONS for m in ("beam", "greedy", "sample"))


def test_the_service_caches_exactly_what_the_registry_calls_deterministic(model, tmp_path):
    from packseq.server.service import Service
    from packseq.server.settings import Settings

    service = Service(model, Settings(session_db=tmp_path / "s.db"))
    try:
        for name in [*methods_for(model), None]:
            options = PlanOptions(method=name)
            expected = service.normalise(options).method_for(model).is_deterministic(options)
            assert (service._result_key("plan", ["x"], options) is not None) == expected, name
        for family in model.families:  # a registered family is deterministic, so it is cached
            assert service._result_key("plan", ["x"], PlanOptions(method=family)) is not None, family
    finally:
        service.close()


# --- nobody re-declares a default or a bound ---------------------------------------------------------------


def _defaults() -> dict:
    return {f.name: f.default for f in dataclasses.fields(PlanOptions)}


@pytest.mark.parametrize("verb", ["plan", "predict"])
def test_cli_options_are_plan_options(verb):
    from packseq.cli.main import app

    command = typer.main.get_command(app).commands[verb]  # type: ignore[attr-defined]
    params = {p.name: p for p in command.params}
    for name, default in _defaults().items():
        if name == "stack_height":  # a session option; plan and predict do not take it
            assert name not in params
            continue
        param = params[name]
        assert param.opts == ["--" + name.replace("_", "-")]
        assert param.default == (default or 0 if name == "max_length" else default), name  # CLI: 0 = no limit
        if name != "method":
            assert param.help == PlanOptions.field_info(name)[1]["help"], name


def _bounds(prop: dict) -> dict:
    prop = prop.get("anyOf", [prop])[0]
    keys = {"minimum": "ge", "exclusiveMinimum": "gt", "maximum": "le"}
    return {keys[k]: v for k, v in prop.items() if k in keys}


@pytest.mark.parametrize("schema", ["PredictRequest", "SessionCreate"])
def test_request_schema_is_plan_options(schema):
    from packseq.server import schemas

    model = getattr(schemas, schema)
    props = model.model_json_schema()["properties"]
    for name, default in _defaults().items():
        if name not in props:
            assert schema == "PredictRequest" and name == "stack_height"
            continue
        assert model.model_fields[name].default == default, name
        meta = PlanOptions.field_info(name)[1]
        assert _bounds(props[name]) == {k: meta[k] for k in ("ge", "gt", "le") if k in meta}, name
        assert props[name]["description"].startswith(meta["help"]), name


def test_request_validates_into_plan_options():
    from packseq.server.schemas import SessionCreate

    body = SessionCreate.model_validate({"objects": ["banana"], "method": "Beam-N", "max_length": 0})
    assert body.plan_options() == PlanOptions(method="beam-n", max_length=None)


def test_client_declares_no_defaults():
    from packseq.client import AsyncClient, Client, _body

    for route in (Client.predict, Client.plan, Client.start_session, AsyncClient.predict, AsyncClient.start_session):
        params = inspect.signature(route).parameters
        assert list(params) == ["self", "objects", "options", "changes"], route.__name__
    assert _body(["banana"], None, {}, session=True) == {"objects": ["banana"], **PlanOptions().to_dict()}
    plan_body = _body(["banana"], None, {"beam_width": 2}, session=False)
    expected = {"objects": ["banana"], **PlanOptions(beam_width=2).to_dict()}
    del expected["stack_height"]
    assert plan_body == expected
    assert set(CHAIN_METHOD_NAMES) >= {"beam", "beam-3", "beam-n", "greedy", "random", "sample"}
