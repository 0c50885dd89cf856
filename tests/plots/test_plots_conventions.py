"""scikit-learn's Display convention, on every display: the constructor takes the plotted data (plain names),
``from_*`` builds the same object as the constructor given that data, only ``figure_``/``ax_``/``axes_`` carry a
trailing underscore, ``plot(ax=...)`` draws only inside the caller's axes, and notebooks get a PNG."""

from __future__ import annotations

import inspect
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

from packseq.data import Dataset
from packseq.errors import InputError
from packseq.markov.chain import MarkovChain
from packseq.plots import (
    ChainDisplay,
    DurationsDisplay,
    LevelsDisplay,
    OrientationsDisplay,
    PlacementErrorsDisplay,
    PlacementsDisplay,
    PlacementStepsDisplay,
    StudyDisplay,
    SweepDisplay,
)
from packseq.plots._display import Display
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_png_not_blank, assert_svg_not_blank

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz dot is not installed")
PLOTTED = {"figure_", "ax_", "axes_"}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Dataset:
    return Dataset.open(write_dataset(tmp_path_factory.mktemp("boxed"), participants=3, scenes_per_participant=3))


def _builders(ds: Dataset) -> dict[str, Callable[[], Display]]:
    """Every display, built by each of its ``from_*`` classmethods (fresh objects on each call)."""
    objects = list(dict.fromkeys(o for s in ds for o in s.order))
    report = {"study_id": "s", "conditions": {"real": {"human": 2, "computer": 1}, "random": {"human": 0}}}
    chain = MarkovChain.fit(ds.orders(), min_support=0.1)
    rows = [r.as_dict() for r in _sweep_rows(ds)]
    return {
        "durations.from_dataset": lambda: DurationsDisplay.from_dataset(ds),
        "durations.from_durations": lambda: DurationsDisplay.from_durations([60.0, 80.0, 95.0], [10, 12, 14]),
        "placements.from_dataset": lambda: PlacementsDisplay.from_dataset(ds, objects=objects[:5]),
        "placements.from_translations": lambda: PlacementsDisplay.from_translations({"x": [[0.5, 0, 0.5], [0, 0, 0]]}),
        "orientations.from_dataset": lambda: OrientationsDisplay.from_dataset(ds, objects=objects[:2]),
        "orientations.from_rotations": lambda: OrientationsDisplay.from_rotations({"x": [np.eye(3)] * 2}),
        "sweep.from_sequences": lambda: SweepDisplay.from_sequences(ds.orders(), "0.1:0.5:0.1"),
        "sweep.from_rows": lambda: SweepDisplay.from_rows(rows[::-1], chosen=0.2),
        "study.from_report": lambda: StudyDisplay.from_report(report),
        "chain.from_chain": lambda: ChainDisplay.from_chain(chain, title="toy"),
        "placement.from_scene": lambda: PlacementStepsDisplay.from_scene(list(ds), next(iter(ds)).name),
        "placement-errors.from_evaluation": lambda: PlacementErrorsDisplay.from_evaluation(
            {"per_object": {"learned": {"013 apple": {"error_cm_median": 8.0}, "011 banana": {"error_cm_median": 9.5}}}}
        ),
        "levels.from_chain": lambda: LevelsDisplay.from_chain(chain, "<start>"),
    }


def _sweep_rows(ds: Dataset) -> list[Any]:
    from packseq.markov import mining

    return mining.sweep(ds.orders(), [0.1, 0.2, 0.3])


def _data(display: Display) -> dict[str, Any]:
    """The constructor's parameters, read back from the attributes of the same names."""
    return {name: getattr(display, name) for name in inspect.signature(type(display)).parameters}


def _assert_same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, Mapping):
        assert isinstance(b, Mapping) and list(a) == list(b), where
        for key in a:
            _assert_same(a[key], b[key], f"{where}[{key!r}]")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=where)
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), where
    else:
        assert a == b, where


def _user_figure(display: Display) -> tuple[Figure, list[Any]]:
    """A figure of the caller's with a title and a legend of its own, and as many axes as the display needs."""
    (rows, cols), _ = display._grid()
    fig = Figure(figsize=(12, 9))
    fig.suptitle("my own title")
    axes = fig.subplots(rows + 1, cols, squeeze=False, subplot_kw=display.subplot_kw)
    (mine,) = axes[-1, 0].plot([0, 1], [0, 1], label="my line")
    fig.legend(handles=[mine])
    return fig, list(axes[:-1].flat)


def test_from_star_equals_the_constructor_with_the_same_data(dataset: Dataset) -> None:
    for name, build in _builders(dataset).items():
        display = build()
        again = type(display)(**_data(display))
        _assert_same(vars(again), vars(display), name)
        _assert_same(again.summary(), display.summary(), f"{name}.summary()")


def test_constructor_stores_every_parameter_under_its_plain_name(dataset: Dataset) -> None:
    for name, build in _builders(dataset).items():
        display = build()
        params = set(inspect.signature(type(display)).parameters)
        assert params and params <= set(vars(display)), f"{name}: {params - set(vars(display))} not stored"


def test_only_what_plot_sets_ends_with_an_underscore(dataset: Dataset) -> None:
    for name, build in _builders(dataset).items():
        display = build()
        if isinstance(display, ChainDisplay) and shutil.which("dot") is None:
            continue  # plotting the chain needs Graphviz; its data attributes are checked by the next line
        display.plot()
        public = {a for a in [*vars(display), *dir(display)] if not a.startswith("_")}
        assert {a for a in public if a.endswith("_")} == PLOTTED, name


def test_plot_on_callers_axes_adds_nothing_at_the_figure_level(dataset: Dataset) -> None:
    for name, build in _builders(dataset).items():
        display = build()
        if isinstance(display, ChainDisplay) and shutil.which("dot") is None:
            continue
        fig, axes = _user_figure(display)
        texts, legends = list(fig.texts), list(fig.legends)
        display.plot(ax=axes if len(axes) > 1 else axes[0])
        assert display.figure_ is fig, name
        assert fig.texts == texts, f"{name}: added figure text {[t.get_text() for t in fig.texts[len(texts):]]}"
        assert fig.legends == legends, f"{name}: added a figure legend"
        assert fig._suptitle is not None and fig._suptitle.get_text() == "my own title", name
        assert all(any(ax is a for a in axes) for ax in display.axes_), name


def test_own_figure_gets_its_title_and_legend(dataset: Dataset) -> None:
    """The decorations the caller's axes go without are there on packseq's own figure."""
    durations = _builders(dataset)["durations.from_dataset"]().plot()
    assert "How long packing a box took" in durations.figure_._suptitle.get_text()
    placements = _builders(dataset)["placements.from_dataset"]().plot()
    assert len(placements.figure_.legends) == 1
    assert placements.figure_._suptitle is not None
    orientations = _builders(dataset)["orientations.from_dataset"]().plot()
    assert orientations.figure_._supxlabel is not None  # the angle convention, under every panel


def test_placements_legend_moves_into_the_callers_axes() -> None:
    display = PlacementsDisplay.from_translations({"x": [[0.5, 0, 0.5], [0, 0, 0]]})
    fig = Figure()
    ax = fig.add_subplot()
    display.plot(ax=ax)
    assert not fig.legends
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "one placement",
        "density (KDE; darker: more)",
        "box inner walls (to scale)",
    ]


def test_repr_png_gives_png_bytes(dataset: Dataset) -> None:
    for name, build in _builders(dataset).items():
        display = build()
        if isinstance(display, ChainDisplay) and shutil.which("dot") is None:
            continue
        data = display._repr_png_()
        assert isinstance(data, bytes), name
        assert_png_not_blank(data)
        if not isinstance(display, ChainDisplay):
            assert display.figure_ is not None  # drawn first, kept for later


@needs_dot
def test_chain_is_a_display(tmp_path: Path) -> None:
    chain = MarkovChain.from_probabilities(
        {"<start>": {"003 cracker box": 1.0}, "003 cracker box": {"003 cracker box": 1.0}},
        states=["<start>", "003 cracker box"],
    )
    display = ChainDisplay.from_chain(chain, title="toy")
    assert isinstance(display, Display)
    assert_svg_not_blank(display._repr_svg_(), min_paths=2)
    display.plot()
    assert display.axes_ == [display.ax_] and display.ax_.images  # Graphviz's picture, in an axes
    assert not display.ax_.axison
    assert_png_not_blank(display.save(tmp_path / "c.png"))  # still Graphviz's own PNG


def test_chain_notebook_without_graphviz(monkeypatch: pytest.MonkeyPatch) -> None:
    chain = MarkovChain.from_probabilities({"<start>": {"003 cracker box": 1.0}}, states=["<start>", "003 cracker box"])
    display = ChainDisplay.from_chain(chain)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    for show in (display._repr_svg_, display._repr_png_, display.plot):
        with pytest.raises(InputError, match="apt-get install graphviz"):
            show()
    assert "digraph" in display.dot_source  # the source needs no Graphviz
