"""Figures a paper can use (issue 12): orientations on dials with X on a half circle and every triplet named,
placements as densities with the table and participant marked, durations in one unit with a visible mean."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from packseq.data import Dataset
from packseq.plots import DurationsDisplay, OrientationsDisplay, PlacementsDisplay
from packseq.plots.orientations import DIAL_CENTRES, MIN_ALPHA, degree_label
from packseq.plots.placements import PARTICIPANT, TABLE_SIDE
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_clean_layout


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("readable"), participants=3, scenes_per_participant=3, seed=4)


def test_degree_labels_are_signed_alike() -> None:
    assert [degree_label(a) for a in (0, 45, -45, 90, -90, 180, -180)] == [
        "0°", "+45°", "\u221245°", "+90°", "\u221290°", "180°", "180°",
    ]  # fmt: skip


def test_orientation_triplets_are_named_and_x_is_a_half_circle() -> None:
    rng = np.random.default_rng(0)
    mats = Rotation.random(40, random_state=1).as_matrix()
    display = OrientationsDisplay.from_rotations({"012 strawberry": mats, "025 mug": mats[:5]}).plot()
    assert len(display.axes_) == 2  # one panel per object: its three dials
    assert [ax.get_title() for ax in display.axes_] == ["Strawberry (n=40)", "Mug (n=5)"]
    ax = display.ax_
    segments = ax.collections[0].get_segments()  # the X dial's one segment per placement
    assert len(segments) == 40
    ends = np.array([s[1] for s in segments])
    assert np.all(ends[:, 0] >= DIAL_CENTRES[0] - 1e-9)  # X in [-90, 90]: the right half only
    np.testing.assert_allclose(np.hypot(ends[:, 0] - DIAL_CENTRES[0], ends[:, 1]), 1.0)
    assert ax.collections[0].get_alpha() >= MIN_ALPHA  # visible however many placements
    labels = {t.get_text() for t in ax.texts}
    assert {"+90°", "\u221290°", "0°", "180°", "about X", "about Y (up)", "about Z"} <= labels
    del rng


def test_orientations_every_object_layout(synthetic: Path) -> None:
    display = OrientationsDisplay.from_dataset(Dataset.open(synthetic)).plot()
    assert len(display.axes_) == len(display.objects)
    assert all(ax.get_title().split(" (n=")[0] for ax in display.axes_)
    assert_clean_layout(display.figure_)


def test_placements_show_a_density_and_the_sides(synthetic: Path) -> None:
    ds = Dataset.open(synthetic)
    display = PlacementsDisplay.from_dataset(ds).plot()
    from matplotlib.contour import QuadContourSet

    many = [k for k in display.objects if len(np.unique(display.positions_m[k], axis=0)) >= 3]
    assert many
    for ax, key in zip(display.axes_, display.objects, strict=True):
        contours = [c for c in ax.collections if isinstance(c, QuadContourSet)] or [
            c for c in ax.get_children() if isinstance(c, QuadContourSet)
        ]
        assert bool(contours) == (key in many), key
        assert {TABLE_SIDE, PARTICIPANT} <= {t.get_text() for t in ax.texts}
        assert not ax.containers  # no mean ± SD error bars any more


def test_placements_count_points_outside_the_view() -> None:
    inside = [[0.1 * i, 0, -0.1 * i] for i in range(5)]
    display = PlacementsDisplay.from_translations({"012 strawberry": [*inside, [9.0, 0, 0], [0, 0, -7.0]]}).plot()
    assert "2 outside the view" in display.ax_.get_title()


def test_durations_one_unit_and_visible_mean() -> None:
    display = DurationsDisplay.from_durations([60.0, 80.0, 95.0, 130.0], [10, 12, 14, 18]).plot()
    assert display.median_s == pytest.approx(87.5)
    for ax in display.axes_:
        means = [line for line in ax.get_lines() if line.get_label().startswith("mean")]
        assert len(means) == 1 and means[0].get_linewidth() >= 2
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert not any("min" in t for t in labels)  # seconds throughout
    assert "mean 91.2 s, median 87.5 s" in [t.get_text() for t in display.ax_.get_legend().get_texts()]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(display.figure_).get_renderer()
    display.figure_.draw(renderer)  # runs the layout
    tops = [ax.get_legend().get_title().get_window_extent(renderer).y0 for ax in display.axes_]
    assert tops[0] == pytest.approx(tops[1], abs=1.0)  # the two panel titles at one height
