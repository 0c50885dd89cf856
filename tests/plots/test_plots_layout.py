"""Layout of every matplotlib figure: nothing is cut at the figure's edges (titles, notes, legends, tick labels)
and no legend sits on a plotting area, where it would hide data or have the marked threshold run through it."""

from __future__ import annotations

from pathlib import Path

import pytest

from packseq.data import Dataset
from packseq.plots import DurationsDisplay, OrientationsDisplay, PlacementsDisplay, StudyDisplay, SweepDisplay
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_clean_layout

THREE = "strawberry,pudding box,bleach cleanser"


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # a realistic folder name: the sweep's title names it
    root = tmp_path_factory.mktemp("layout") / "BoxED-Dataset"
    return write_dataset(root, participants=3, scenes_per_participant=3, seed=6)


def _first_object(root: Path) -> str:
    return next(o for s in Dataset.open(root) for o in s.order)


def test_sweep_title_fits_and_legends_leave_the_threshold_line_alone(synthetic: Path) -> None:
    display = SweepDisplay.from_source(synthetic, "0.05:0.5:0.05", chosen=0.1).plot()
    assert_clean_layout(display.figure_)
    renderer = display.figure_.canvas.get_renderer()
    for ax in display.axes_:
        (chosen,) = [line for line in ax.lines if "chosen threshold" in line.get_label()]
        line_box = chosen.get_window_extent(renderer)
        legend_box = ax.get_legend().get_window_extent(renderer)
        assert not line_box.overlaps(legend_box), "the chosen threshold runs through the legend"


def test_durations_layout(synthetic: Path) -> None:
    display = DurationsDisplay.from_dataset(Dataset.open(synthetic)).plot()
    assert_clean_layout(display.figure_)


def test_orientations_footnote_fits(synthetic: Path) -> None:
    """One object per row, as for the thesis's three (checked on the real data below): the footnote is widest."""
    display = OrientationsDisplay.from_dataset(Dataset.open(synthetic), objects=[_first_object(synthetic)]).plot()
    assert_clean_layout(display.figure_)


def test_placements_layout_one_object(synthetic: Path) -> None:
    """The narrowest placements figure (every object's is checked in test_plots_dataset.py)."""
    display = PlacementsDisplay.from_dataset(Dataset.open(synthetic), objects=[_first_object(synthetic)]).plot()
    assert_clean_layout(display.figure_)


def test_study_layout() -> None:
    report = {
        "study_id": "pilot-study-with-a-long-name",
        "conditions": {"real": {"human": 3, "computer": 1}},
    }
    display = StudyDisplay.from_report(report).plot()
    assert_clean_layout(display.figure_)


@pytest.mark.realdata
def test_real_figures_layout(boxed_root: Path) -> None:
    ds = Dataset.open(boxed_root)
    sweep = SweepDisplay.from_source(boxed_root).plot()
    assert_clean_layout(sweep.figure_)
    orientations = OrientationsDisplay.from_dataset(ds, objects=THREE).plot()
    assert_clean_layout(orientations.figure_)
