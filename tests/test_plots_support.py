"""Helpers for the other tests/test_plots_*.py and tests/test_report_*.py: image checks and an independent reader of
the BoxED files (so the plotted numbers are checked against the files, not against packseq's loader)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

HALF_WIDTH_M = 0.345987 / 2
HALF_LENGTH_M = 0.227554 / 2


def assert_png_not_blank(data: bytes | Path, *, min_colours: int = 20, min_ink: float = 0.01) -> None:
    """A decodable PNG with many distinct colours and some non-white pixels."""
    from PIL import Image

    raw = data.read_bytes() if isinstance(data, Path) else data
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    image = Image.open(io.BytesIO(raw)).convert("RGB")
    pixels = np.asarray(image).reshape(-1, 3)
    packed = (pixels[:, 0].astype(np.int32) << 16) | (pixels[:, 1].astype(np.int32) << 8) | pixels[:, 2]
    colours = len(np.unique(packed))
    ink = float(np.mean(np.any(pixels < 240, axis=1)))
    assert colours >= min_colours, f"only {colours} distinct colours"
    assert ink >= min_ink, f"only {ink:.3%} non-white pixels"


def assert_svg_not_blank(data: bytes | str | Path, *, min_paths: int = 10) -> None:
    """An SVG document with drawing in it."""
    text = data.read_text() if isinstance(data, Path) else data.decode() if isinstance(data, bytes) else data
    assert "<svg" in text
    assert text.count("<path") >= min_paths, f"only {text.count('<path')} path elements"


def scene_dirs(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if p.is_dir() and (p / "PickPlace_dataset.json").exists())


def _key(event_id: str) -> str:
    return event_id.split("(Clone)")[0]


def final_events(folder: Path) -> list[dict]:
    """The last event of each unique id (the cleaned placement), straight from the JSON."""
    events = json.loads((folder / "PickPlace_dataset.json").read_text())
    last: dict[str, dict] = {}
    for e in events:
        last.pop(e["id"], None)
        last[e["id"]] = e
    return list(last.values())


def durations_from_files(root: Path) -> tuple[np.ndarray, np.ndarray]:
    """Per scene: seconds from the first to the last trajectory sample of its placed objects, and the count."""
    durations, counts = [], []
    for folder in scene_dirs(root):
        ids = {e["id"] for e in json.loads((folder / "PickPlace_dataset.json").read_text())}
        if not ids:
            continue
        stamps = []
        for ident in ids:
            samples = json.loads((folder / f"{ident}_trajectory.json").read_text())
            stamps += [samples[0]["timeStamp"], samples[-1]["timeStamp"]]
        durations.append((max(stamps) - min(stamps)) / 1000.0)
        counts.append(len(ids))
    return np.array(durations), np.array(counts)


def translations_from_files(root: Path, key: str) -> np.ndarray:
    """Box-normalised place translations of every cleaned placement of ``key``."""
    rows = [e["placeTranslation"] for f in scene_dirs(root) for e in final_events(f) if _key(e["id"]) == key]
    return np.array(rows, dtype=float)


def relative_rotations_from_files(root: Path, key: str) -> np.ndarray:
    """``R_place @ R_initial.T`` of every cleaned placement of ``key`` (initial pose from the same scene)."""
    out = []
    for folder in scene_dirs(root):
        initial = json.loads((folder / "initial_objects.json").read_text())
        start = {}
        for item in initial:
            start.setdefault(item["name"].rsplit("-", 1)[0], np.array(item["rotation"], dtype=float))
        for e in final_events(folder):
            if _key(e["id"]) == key:
                out.append(np.array(e["placeRotation"], dtype=float) @ start[key].T)
    return np.array(out)


def _drawn(fig):
    """Lay out and draw ``fig`` as it is saved (packseq's style, Agg) and return the renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from packseq.plots import style

    canvas = FigureCanvasAgg(fig)
    with style.style():
        canvas.draw()
    return canvas.get_renderer()


def assert_clean_layout(fig, *, legends_clear: bool = True, tolerance_px: float = 0.5) -> None:
    """Draw ``fig`` once as it is saved and check its layout.

    Nothing is cut: everything drawn — each panel with its ticks, labels, title and legend, and the figure's own
    title, notes and legends — lies inside the figure's edges (matplotlib's tight boxes of what is drawn).
    With ``legends_clear``, no legend covers a panel's plotting area (so no curve or marked line runs through one).
    """
    from matplotlib.legend import Legend

    renderer = _drawn(fig)
    parts = [(f"panel {i} {ax.get_title()!r}", ax.get_tightbbox(renderer)) for i, ax in enumerate(fig.axes)]
    parts += [(f"text {t.get_text()!r}", t.get_window_extent(renderer)) for t in fig.texts if t.get_text()]
    parts += [(f"figure legend {i}", legend.get_window_extent(renderer)) for i, legend in enumerate(fig.legends)]
    width, height = fig.bbox.width, fig.bbox.height

    def inside(box) -> bool:
        low, high = -tolerance_px, tolerance_px
        return box.x0 >= low and box.y0 >= low and box.x1 <= width + high and box.y1 <= height + high

    cut = [
        f"{name} at x {box.x0:.0f}..{box.x1:.0f}, y {box.y0:.0f}..{box.y1:.0f}"
        for name, box in parts
        if box is not None and not inside(box)
    ]
    assert not cut, f"cut at the edge of the {width:.0f} x {height:.0f} px figure: {cut}"
    if not legends_clear:
        return
    panels = [ax for ax in fig.axes if ax.get_visible()]
    for legend in fig.findobj(Legend):
        box = legend.get_window_extent(renderer)
        for ax in panels:
            area = ax.bbox
            overlap_x = min(box.x1, area.x1) - max(box.x0, area.x0)
            overlap_y = min(box.y1, area.y1) - max(box.y0, area.y0)
            assert overlap_x <= 1 or overlap_y <= 1, f"a legend covers a panel: {[t.get_text() for t in legend.texts]}"
