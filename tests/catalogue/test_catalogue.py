from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from packseq.catalogue import CATALOGUE, resolve, resolve_in_vocabulary
from packseq.errors import PackseqError, UnknownObjectError


def test_catalogue_has_the_24_boxed_objects_in_ycb_order() -> None:
    assert len(CATALOGUE) == 24
    numbers = [e.ycb for e in CATALOGUE]
    assert numbers == sorted(numbers)
    assert CATALOGUE.keys[0] == "002 masterchef can"
    assert CATALOGUE.keys[-1] == "103 toothpaste"


@pytest.mark.parametrize(
    "name",
    ["003", "3", "cracker box", "Cracker Box", "003 cracker box", "  CRACKER   box ", "003 cracker box(Clone)-8620"],
)
def test_spellings_of_the_cracker_box(name: str) -> None:
    assert resolve(name) == "003 cracker box"


def test_known_variants() -> None:
    assert resolve("tomato coup can") == "005 tomato soup can"
    assert resolve("master chef can") == "002 masterchef can"
    assert resolve("058 golf ball-23680") == "058 golf ball"


def test_unknown_name_suggests_the_closest() -> None:
    with pytest.raises(UnknownObjectError) as info:
        resolve("crakcer box")
    assert info.value.suggestions[0] == "003 cracker box"
    assert "003 cracker box" in str(info.value)
    assert isinstance(info.value, PackseqError)


def test_vocabulary_resolution_for_non_boxed_models() -> None:
    vocab = ["Widget", "gadget"]
    assert resolve_in_vocabulary("widget", vocab) == "Widget"
    with pytest.raises(UnknownObjectError) as info:
        resolve_in_vocabulary("gadgte", vocab)
    assert info.value.suggestions[0] == "gadget"


entries = st.sampled_from(list(CATALOGUE))


@given(entries, st.sampled_from(["key", "short", "name", "ycb"]), st.booleans(), st.integers(0, 3))
def test_every_spelling_resolves_to_its_key(entry, form, upper, pad) -> None:  # type: ignore[no-untyped-def]
    text = getattr(entry, form)
    text = text.upper() if upper else text.lower()
    assert resolve(" " * pad + text + " " * pad) == entry.key


@given(st.text(min_size=1, max_size=30))
def test_resolution_either_succeeds_or_raises_unknown_object(text: str) -> None:
    try:
        key = resolve(text)
    except UnknownObjectError as exc:
        assert exc.suggestions  # always something to suggest
    else:
        assert key in CATALOGUE.keys


@pytest.mark.parametrize(
    ("typed", "expected"),
    [
        ("cracker", ["003 cracker box"]),
        ("strawbery", ["012 strawberry"]),
        ("ball", ["058 golf ball", "057 racquetball"]),
    ],
)
def test_suggestions_are_the_close_names_only(typed: str, expected: list[str]) -> None:
    assert CATALOGUE.suggest(typed) == expected
