"""What every matplotlib Display sets after ``plot()``, alike: ``figure_``, ``axes_`` (a flat list of every panel
drawn, in reading order) and ``ax_`` (the first panel, ``axes_[0]``)."""

from __future__ import annotations

import pytest
from matplotlib.axes import Axes

from packseq.data import Dataset
from packseq.plots import DurationsDisplay, OrientationsDisplay, PlacementsDisplay, StudyDisplay, SweepDisplay
from tests.fixtures.factories import write_dataset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Dataset:
    return Dataset.open(write_dataset(tmp_path_factory.mktemp("boxed"), participants=3, scenes_per_participant=3))


def _displays(ds: Dataset) -> dict[str, tuple[object, int]]:
    """Each display with the number of panels it draws (counted from what it shows, not from its grid)."""
    objects = list(dict.fromkeys(o for s in ds for o in s.order))
    report = {"study_id": "s", "conditions": {"real": {"human": 2, "computer": 1}, "random": {"human": 0}}}
    return {
        "durations": (DurationsDisplay.from_dataset(ds), 2),  # histogram, duration against objects
        "placements, one object": (PlacementsDisplay.from_dataset(ds, objects=objects[:1]), 1),
        "placements, five objects": (PlacementsDisplay.from_dataset(ds, objects=objects[:5]), 5),  # 4 + 1 of 8
        "orientations": (OrientationsDisplay.from_dataset(ds, objects=objects[:2]), 2),  # X, Y, Z dials per panel
        "sweep": (SweepDisplay.from_sequences(ds.orders(), "0.1:0.5:0.1"), 3),  # (a), (b), (c); the twin is no panel
        "study": (StudyDisplay.from_report(report), 1),
    }


def test_every_display_lists_its_panels_alike(dataset: Dataset) -> None:
    assert len({o for s in dataset for o in s.order}) >= 5, "want small multiples with a last row not full"
    for name, (display, panels) in _displays(dataset).items():
        assert display.plot() is display, name
        assert isinstance(display.axes_, list), f"{name}: axes_ is {type(display.axes_).__name__}"
        assert len(display.axes_) == panels, name
        assert all(isinstance(ax, Axes) and ax.get_visible() for ax in display.axes_), name
        assert display.ax_ is display.axes_[0], name
        assert all(ax.figure is display.figure_ for ax in display.axes_), name
        assert len(set(map(id, display.axes_))) == panels, name
        # reading order: row by row, left to right
        cells = [ax.get_subplotspec().rowspan.start * 100 + ax.get_subplotspec().colspan.start for ax in display.axes_]
        assert cells == sorted(cells), name
        display.close()
        assert not hasattr(display, "axes_") and not hasattr(display, "ax_"), name


def test_axes_on_callers_figure_are_listed_in_the_callers_order() -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    right, left = fig.subplots(1, 2)[::-1]
    display = DurationsDisplay.from_durations([60.0, 80.0, 95.0], [10, 12, 14]).plot(ax=[right, left])
    assert display.axes_ == [right, left] and display.ax_ is right
    assert display.ax_.patches  # the histogram went on the first axes given
