"""Thesis Figure 4.15: one state's level table as a layered graph, from a chain or a model file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.errors import InputError
from packseq.markov.chain import MarkovChain
from packseq.modelfile import load_model
from packseq.plots import LevelsDisplay
from tests.fixtures.plots import assert_png_not_blank

DEFAULT_MODEL = Path(__file__).parents[2] / "src" / "packseq" / "resources" / "default_model.json"


def _toy() -> MarkovChain:
    """The thesis's example: bleach cleanser -> mustard bottle / tomato soup can -> master chef can."""
    return MarkovChain.from_probabilities(
        {
            "<start>": {"021 bleach cleanser": 1.0},
            "021 bleach cleanser": {"006 mustard bottle": 0.6, "005 tomato soup can": 0.4},
            "005 tomato soup can": {"002 masterchef can": 1.0},
            "006 mustard bottle": {"005 tomato soup can": 1.0},
        },
        states=["<start>", "021 bleach cleanser", "006 mustard bottle", "005 tomato soup can", "002 masterchef can"],
    )


def test_levels_are_the_chains_level_table() -> None:
    chain = _toy()
    display = LevelsDisplay.from_chain(chain, "021 bleach cleanser")
    assert display.levels == [[(s, p) for s, p in level] for level in chain.levels("021 bleach cleanser")]
    assert [s for s, _ in display.levels[0]] == ["006 mustard bottle", "005 tomato soup can"]
    assert [s for s, _ in display.levels[1]] == ["002 masterchef can"]  # the grandchild, through the soup can
    # links join consecutive rows only, and each is a transition of the chain
    assert ("005 tomato soup can", "002 masterchef can", 1.0) in display.links
    assert ("006 mustard bottle", "005 tomato soup can", 1.0) not in display.links  # same row
    for a, b, p in display.links:
        assert p == pytest.approx(chain.probability(a, b)) and p > 0
    display.plot()
    texts = [t.get_text() for t in display.ax_.texts]
    assert any(t.startswith("Master Chef Can") for t in texts) and "level 2" in texts


def test_per_level_caps_rows_and_counts_the_rest() -> None:
    model = load_model(DEFAULT_MODEL)
    full = LevelsDisplay.from_model(model, "bleach", per_level=None)
    capped = LevelsDisplay.from_model(model, "bleach", per_level=2)
    assert capped.source == "021 bleach cleanser"
    for shown, whole, hidden in zip(capped.levels, full.levels, capped.hidden, strict=True):
        assert shown == whole[:2] and hidden == len(whole) - len(shown)


def test_unknown_or_dead_end_state_is_refused() -> None:
    with pytest.raises(InputError, match="not a state"):
        LevelsDisplay.from_chain(_toy(), "101 bread")
    with pytest.raises(InputError, match="level table is empty"):
        LevelsDisplay.from_chain(_toy(), "002 masterchef can")


def test_cli_levels(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "levels.png"
    code = main(["plot", "levels", str(DEFAULT_MODEL), "bleach", "-o", str(out), "--dpi", "40", "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    doc = json.loads(captured.out)
    assert doc["figure"] == "levels" and doc["source"] == "021 bleach cleanser" and len(doc["levels"]) >= 2
    assert_png_not_blank(out)
    code = main(["plot", "levels", str(DEFAULT_MODEL), "no such thing", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("error:") and len(err.strip().splitlines()) == 1
