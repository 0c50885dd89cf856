"""Dataset figures (durations, placements, orientations) on synthetic and real data: the plotted numbers
are checked against the files read independently, and the images must not be blank."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

from packseq.data import Dataset
from packseq.errors import InputError, UnknownObjectError
from packseq.plots import DurationsDisplay, OrientationsDisplay, PlacementsDisplay
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import (
    HALF_LENGTH_M,
    HALF_WIDTH_M,
    assert_clean_layout,
    assert_png_not_blank,
    assert_svg_not_blank,
    durations_from_files,
    relative_rotations_from_files,
    scene_dirs,
    translations_from_files,
)

DPI = 40
THREE = "strawberry,pudding box,bleach cleanser"


def _rotate_files(root: Path, seed: int = 5) -> None:
    """Give every placement a random rotation and every initial object a fixed non-trivial one."""
    rng = np.random.default_rng(seed)
    start = Rotation.from_euler("YXZ", [0, -90, 0], degrees=True).as_matrix().tolist()
    for folder in scene_dirs(root):
        path = folder / "PickPlace_dataset.json"
        events = json.loads(path.read_text())
        for e in events:
            e["placeRotation"] = Rotation.random(random_state=rng).as_matrix().tolist()
        path.write_text(json.dumps(events))
        path = folder / "initial_objects.json"
        initial = json.loads(path.read_text())
        for item in initial:
            item["rotation"] = start
        path.write_text(json.dumps(initial))


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = write_dataset(tmp_path_factory.mktemp("boxed"), participants=4, scenes_per_participant=4, seed=11)
    _rotate_files(root)
    return root


@pytest.fixture(scope="module")
def real(boxed_root: Path) -> Dataset:
    return Dataset.open(boxed_root)


def _sorted_rows(a: np.ndarray) -> np.ndarray:
    """Rows in lexicographic order (scene folders sort as text, the loader by number)."""
    return a[np.lexsort(a.T[::-1])]


# --- durations ---------------------------------------------------------------------------------------


def _check_durations(display: DurationsDisplay, root: Path) -> None:
    durations, counts = durations_from_files(root)
    order = np.argsort(display.durations_s)
    np.testing.assert_allclose(np.sort(durations), display.durations_s[order], atol=1e-9)
    shape, loc, scale = stats.gamma.fit(durations, floc=0)
    assert loc == 0
    # packseq.data.stats rounds its fits to 4 decimals
    assert display.gamma_shape == pytest.approx(shape, abs=1e-4)
    assert display.gamma_scale == pytest.approx(scale, abs=1e-4)
    assert display.slope == pytest.approx(np.polyfit(counts, durations, 1)[0], abs=1e-4)
    assert display.mean_s == pytest.approx(durations.mean())


def test_durations_synthetic(synthetic: Path, tmp_path: Path) -> None:
    display = DurationsDisplay.from_dataset(Dataset.open(synthetic))
    _check_durations(display, synthetic)
    # the factory makes every event last 4 s, so duration = 4 s x events (re-placements included)
    assert display.slope > 0
    assert display.plot() is display and display.figure_ is not None and len(display.axes_) == 2
    assert_png_not_blank(display.save(tmp_path / "d.png", dpi=DPI))
    assert_svg_not_blank(display.save(tmp_path / "d.svg"))


def test_durations_from_numbers_and_errors() -> None:
    display = DurationsDisplay.from_durations([60.0, 80.0, 100.0, 120.0], [10, 12, 14, 16])
    assert display.slope == pytest.approx(10.0, abs=1e-4)
    assert display.intercept == pytest.approx(-40.0)
    with pytest.raises(InputError, match="positive"):
        DurationsDisplay.from_durations([0.0, 10.0], [1, 2])
    with pytest.raises(InputError, match="equal-length"):
        DurationsDisplay.from_durations([1.0, 2.0], [1])
    same = DurationsDisplay.from_durations([50.0, 70.0], [5, 5])
    assert np.isnan(same.slope)  # nothing to regress on, and no crash when drawn
    same.plot()
    flat = DurationsDisplay.from_durations([60.0, 60.0, 60.0], [4, 5, 6])
    assert np.isnan(flat.gamma_shape) and flat.slope == pytest.approx(0.0, abs=1e-9)
    flat.plot()


def test_no_pyplot_no_gui_backend(tmp_path: Path) -> None:
    """Rendering never imports pyplot, so it needs no screen and leaves a notebook's backend alone."""
    import subprocess
    import sys

    code = (
        "import sys; from packseq.plots import DurationsDisplay; "
        f"DurationsDisplay.from_durations([50.0, 60.0, 80.0], [4, 5, 7]).save({str(tmp_path / 'd.png')!r}); "
        "print('matplotlib.pyplot' in sys.modules)"
    )
    env = {"PATH": "/usr/bin:/bin", "MPLBACKEND": "TkAgg"}  # a GUI backend that would fail without a display
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "False"
    assert_png_not_blank(tmp_path / "d.png")


def test_durations_on_callers_axes() -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(1, 2)
    display = DurationsDisplay.from_durations([60.0, 80.0, 95.0], [10, 12, 14]).plot(ax=axes)
    assert display.figure_ is fig
    with pytest.raises(InputError, match="needs 2 axes"):
        display.plot(ax=axes[0])


@pytest.mark.realdata
def test_durations_real(real: Dataset, boxed_root: Path, tmp_path: Path) -> None:
    display = DurationsDisplay.from_dataset(real)
    _check_durations(display, boxed_root)
    assert len(display.durations_s) == len(real)
    assert 3.0 < display.slope < 6.0  # the thesis reports about 4 s per object
    assert_png_not_blank(display.save(tmp_path / "d.png", dpi=DPI))


# --- placements --------------------------------------------------------------------------------------


def _check_placements(display: PlacementsDisplay, root: Path) -> None:
    for key in display.objects:
        t = translations_from_files(root, key)
        metres = np.column_stack([t[:, 0] * HALF_WIDTH_M, t[:, 2] * HALF_LENGTH_M])
        assert display.counts[key] == len(t)
        np.testing.assert_allclose(display.means_m[key], metres.mean(axis=0), atol=1e-12)
        if len(t) > 1:
            np.testing.assert_allclose(display.stds_m[key], metres.std(axis=0, ddof=1), atol=1e-12)
        else:
            assert np.isnan(display.stds_m[key]).all()
        np.testing.assert_allclose(display.translations[key].mean(axis=0), t.mean(axis=0), atol=1e-12)


def test_placements_synthetic_all_objects(synthetic: Path, tmp_path: Path) -> None:
    ds = Dataset.open(synthetic)
    display = PlacementsDisplay.from_dataset(ds)
    present = {o for s in ds for o in s.order}
    assert set(display.objects) == present
    _check_placements(display, synthetic)
    display.plot()
    assert display.ax_.get_subplotspec().get_gridspec().ncols == 4  # small multiples, four to a row
    assert len(display.axes_) == len(present) and all(ax.get_visible() for ax in display.axes_)
    hidden = [ax for ax in display.figure_.axes if not ax.get_visible()]
    assert len(hidden) == -len(present) % 4  # the empty cells of the last row, not listed in axes_
    assert_clean_layout(display.figure_)
    assert_png_not_blank(display.save(tmp_path / "p.png", dpi=DPI))


def test_placements_objects_resolve_and_order(synthetic: Path) -> None:
    ds = Dataset.open(synthetic)
    present = list(dict.fromkeys(o for s in ds for o in s.order))[:2][::-1]
    names = ", ".join(p.split(" ", 1)[1].upper() for p in present)
    display = PlacementsDisplay.from_dataset(ds, objects=names)
    assert display.objects == present
    with pytest.raises(UnknownObjectError, match="did you mean"):
        PlacementsDisplay.from_dataset(ds, objects="strawbery pie")
    with pytest.raises(InputError, match="names no object"):
        PlacementsDisplay.from_dataset(ds, objects=" , ")


def test_placements_box_is_drawn_to_scale() -> None:
    from matplotlib.patches import Rectangle

    display = PlacementsDisplay.from_translations({"012 strawberry": [[1, 0, 1], [-1, 0.5, -1], [0, 0, 0]]}).plot()
    np.testing.assert_allclose(display.positions_m["012 strawberry"][0], [HALF_WIDTH_M, HALF_LENGTH_M])
    boxes = [p for p in display.ax_.patches if isinstance(p, Rectangle)]
    assert len(boxes) == 1
    assert boxes[0].get_width() == pytest.approx(0.345987)
    assert boxes[0].get_height() == pytest.approx(0.227554)
    assert display.ax_.get_aspect() == 1.0


@pytest.mark.realdata
def test_placements_real(real: Dataset, boxed_root: Path, tmp_path: Path) -> None:
    display = PlacementsDisplay.from_dataset(real, objects=THREE)
    assert display.objects == ["012 strawberry", "008 pudding box", "021 bleach cleanser"]
    _check_placements(display, boxed_root)
    assert_svg_not_blank(display.save(tmp_path / "p.svg"), min_paths=100)


# --- orientations ------------------------------------------------------------------------------------


def test_unity_yaw_sign_and_axis() -> None:
    """A Unity turn of +30 degrees about Y (x axis towards -z, clockwise seen from above) reads as Y = +30."""
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    yaw = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    display = OrientationsDisplay.from_rotations({"025 mug": [yaw, np.eye(3)]})
    np.testing.assert_allclose(display.angles_deg["025 mug"], [[0, 30, 0], [0, 0, 0]], atol=1e-9)
    tilt = Rotation.from_euler("YXZ", [10, 20, 30], degrees=True).as_matrix()
    np.testing.assert_allclose(OrientationsDisplay.from_rotations({"x": [tilt]}).angles_deg["x"], [[20, 10, 30]])


def test_orientations_synthetic(synthetic: Path, tmp_path: Path) -> None:
    ds = Dataset.open(synthetic)
    keys = sorted({o for s in ds for o in s.order})[:3]
    display = OrientationsDisplay.from_dataset(ds, objects=keys)
    for key in keys:
        expected = Rotation.from_matrix(relative_rotations_from_files(synthetic, key)).as_euler("YXZ", degrees=True)
        np.testing.assert_allclose(display.angles_deg[key], expected[:, [1, 0, 2]], atol=1e-6)
        assert display.counts[key] == len(expected)
    world = OrientationsDisplay.from_dataset(ds, objects=keys[:1], reference="world")
    assert not np.allclose(world.angles_deg[keys[0]], display.angles_deg[keys[0]])
    display.plot()
    assert len(display.axes_) == 3 and display.ax_.get_subplotspec().get_geometry()[:2] == (3, 1)
    assert all(ax.name == "rectilinear" and not ax.axison for ax in display.axes_)  # dials, not polar axes
    assert_png_not_blank(display.save(tmp_path / "o.png", dpi=DPI))
    with pytest.raises(InputError, match="reference"):
        OrientationsDisplay.from_dataset(ds, reference="body")


def test_orientation_statistics() -> None:
    same = OrientationsDisplay.from_rotations({"a": [np.eye(3)] * 5})
    np.testing.assert_allclose(same.resultant_length["a"], [1, 1, 1])
    spread = [Rotation.from_euler("Y", a, degrees=True).as_matrix() for a in (0, 90, 180, 270)]
    assert OrientationsDisplay.from_rotations({"a": spread}).resultant_length["a"][1] == pytest.approx(0, abs=1e-9)


@pytest.mark.realdata
def test_orientations_real(real: Dataset, boxed_root: Path, tmp_path: Path) -> None:
    display = OrientationsDisplay.from_dataset(real, objects=THREE)
    key = "021 bleach cleanser"
    expected = Rotation.from_matrix(relative_rotations_from_files(boxed_root, key)).as_euler("YXZ", degrees=True)
    np.testing.assert_allclose(_sorted_rows(display.angles_deg[key]), _sorted_rows(expected[:, [1, 0, 2]]), atol=1e-6)
    # the bleach cleanser mostly stands as it stood on the table: small tilts about X and Z
    assert display.resultant_length[key][0] > 0.8 and display.resultant_length[key][2] > 0.8
    assert_png_not_blank(display.save(tmp_path / "o.png", dpi=DPI))
