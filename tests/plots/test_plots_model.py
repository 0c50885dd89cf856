"""Sweep and chain figures: the sweep's numbers are packseq.markov.mining's, the chain's layers are breadth-first
depths, and Graphviz renders (or, where it is missing, only .dot works and the error says how to get it)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from packseq.data import Dataset
from packseq.errors import InputError
from packseq.markov import mining
from packseq.markov.chain import MarkovChain
from packseq.modelfile import load_model
from packseq.plots import ChainDisplay, SweepDisplay
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_png_not_blank, assert_svg_not_blank

DPI = 40
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot is not installed")


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("boxed"), participants=4, scenes_per_participant=4, seed=2)


# --- sweep -------------------------------------------------------------------------------------------


def test_sweep_equals_mining(synthetic: Path, tmp_path: Path) -> None:
    orders = Dataset.open(synthetic).orders()
    display = SweepDisplay.from_sequences(orders, "0.05:0.5:0.05", chosen=0.12)
    grid = sorted([*mining.parse_range("0.05:0.5:0.05"), 0.12])
    rows = mining.sweep(orders, grid)
    np.testing.assert_allclose(display.thresholds, grid)
    assert display.transitions.tolist() == [r.transitions for r in rows]
    assert display.covered.tolist() == [r.objects - r.unreachable for r in rows]
    assert display.cyclic_transitions.tolist() == [r.cyclic_transitions for r in rows]
    assert display.chosen_row == rows[grid.index(0.12)].as_dict()
    assert np.all(np.diff(display.transitions) <= 0)  # a higher threshold never keeps more
    display.plot()
    assert len(display.axes_) == 3
    assert any(line.get_xdata()[0] == 0.12 for line in display.axes_[0].lines)  # the chosen mark
    assert_png_not_blank(display.save(tmp_path / "s.png", dpi=DPI))


def test_sweep_from_rows_validates() -> None:
    with pytest.raises(InputError, match="no threshold"):
        SweepDisplay.from_rows([])
    with pytest.raises(InputError, match="lack"):
        SweepDisplay.from_rows([{"min_support": 0.1}])


@pytest.mark.realdata
def test_sweep_real(boxed_root: Path, tmp_path: Path) -> None:
    display = SweepDisplay.from_source(boxed_root)
    assert display.chosen == 0.032 and display.chosen_row is not None
    assert display.chosen_row["unreachable"] == 0  # the thesis's guideline 1 holds at its threshold
    assert display.n_sequences == len(Dataset.open(boxed_root))
    assert_svg_not_blank(display.save(tmp_path / "s.svg"))


# --- chain -------------------------------------------------------------------------------------------


def _toy() -> MarkovChain:
    return MarkovChain.from_probabilities(
        {
            "<start>": {"003 cracker box": 0.7, "004 sugar box": 0.3},
            "003 cracker box": {"004 sugar box": 0.6, "012 strawberry": 0.4},
            "004 sugar box": {"012 strawberry": 0.5, "003 cracker box": 0.25, "004 sugar box": 0.25},
            "012 strawberry": {"012 strawberry": 1.0},
        },
        states=["<start>", "003 cracker box", "004 sugar box", "012 strawberry", "101 bread"],
    )


def test_chain_layers_are_bfs_depths() -> None:
    display = ChainDisplay.from_chain(_toy(), title="toy")
    assert display.layers == [["<start>"], ["003 cracker box", "004 sugar box"], ["012 strawberry"]]
    assert display.unreachable == ["101 bread"]
    assert sorted((a, b) for a, b, _ in display.back_edges) == [
        ("003 cracker box", "004 sugar box"),
        ("004 sugar box", "003 cracker box"),
    ]
    assert len(display.edges) == 8
    dot = display.dot_source
    assert "rank=same" in dot and '"Cracker Box' in dot and "0.70" in dot
    assert "↻ 0.25" in dot  # the self-loop is written in its node
    assert display.summary()["transitions"] == 8
    thin = ChainDisplay.from_chain(_toy(), min_probability=0.3)
    assert all(p > 0.3 for _, _, p in thin.edges)


def test_chain_dot_needs_no_graphviz(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    display = ChainDisplay.from_chain(_toy())
    path = display.save(tmp_path / "c.dot")
    assert path.read_text() == display.dot_source
    with pytest.raises(InputError, match="apt-get install graphviz"):
        display.save(tmp_path / "c.svg")
    with pytest.raises(InputError, match="unknown output extension"):
        display.save(tmp_path / "c.pdf")


@needs_dot
def test_chain_renders(tmp_path: Path) -> None:
    display = ChainDisplay.from_chain(_toy(), title="toy")
    assert_svg_not_blank(display.save(tmp_path / "c.svg"), min_paths=8)
    assert_png_not_blank(display.save(tmp_path / "c.png"))


def test_default_model_chain(tmp_path: Path) -> None:
    model = load_model(None)
    display = ChainDisplay.from_model(model)
    assert "support threshold" in display.title
    assert set(display.states) == set(model.chain.states)
    for a, b, p in display.edges:
        assert p == pytest.approx(model.chain.probability(a, b))
    assert display.save(tmp_path / "c.dot").read_text().count("->") == sum(a != b for a, b, _ in display.edges)


def test_chain_is_pruned_to_each_states_strongest_transitions() -> None:
    chain = _toy()
    display = ChainDisplay.from_chain(chain, top_k=1, min_probability=0.0)
    for state in chain.states:
        row = chain.successors(state)
        drawn = [(b, p) for a, b, p in display.edges if a == state]
        assert len(drawn) == min(1, len(row))
        if row:
            assert drawn[0][1] == max(row.values())
    assert display.total_transitions == 8
    assert "showing 4 of 8 transitions" in display.pruning and "--top-k 0" in display.pruning
    assert display.pruning in display.dot_source.replace("\n", " ")  # stated in the figure's title
    assert ChainDisplay.from_chain(chain, top_k=None, min_probability=0.0).pruning is None


@needs_dot
def test_default_chain_has_no_colliding_labels() -> None:
    from tests.fixtures.plots import overlapping_texts, svg_text_boxes

    svg = ChainDisplay.from_model(load_model(None)).render("svg").decode()
    assert len(svg_text_boxes(svg)) > 50  # node names, edge probabilities and the title are all read
    assert overlapping_texts(svg) == []


@needs_dot
def test_label_check_sees_a_collision() -> None:
    from tests.fixtures.plots import overlapping_texts

    svg = '<svg><text x="10" y="10" font-size="10">0.25</text><text x="12" y="12" font-size="10">0.30</text></svg>'
    assert overlapping_texts(svg) == [("0.25", "0.30")]


@needs_dot
@pytest.mark.realdata
def test_chain_at_the_thesis_threshold_is_readable(boxed_root: Path) -> None:
    from tests.fixtures.plots import overlapping_texts

    chain = MarkovChain.fit(Dataset.open(boxed_root).orders(), min_support=0.032)
    display = ChainDisplay.from_chain(chain)
    assert len(display.edges) <= 3 * len(chain.states) < chain.n_transitions
    assert overlapping_texts(display.render("svg").decode()) == []
