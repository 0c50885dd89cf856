"""Offscreen pictures of the box: a top view and a perspective view, and a GIF/MP4 of an episode.

MuJoCo renders without a display through EGL (``MUJOCO_GL=egl``, the default set here; Debian packages
``libegl1 libgl1-mesa-dri``) or OSMesa (``MUJOCO_GL=osmesa``, ``libosmesa6``). No context: one error line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from packseq._extras import require
from packseq.errors import InputError

__all__ = ["VIEWS", "Recorder", "png_bytes", "render", "save_image", "save_video"]

VIEWS = {
    "top": {"lookat": (0.0, 0.0, 0.08), "distance": 0.62, "elevation": -90.0, "azimuth": 90.0},
    "perspective": {"lookat": (0.0, 0.0, 0.06), "distance": 0.78, "elevation": -42.0, "azimuth": 125.0},
}
"""Free cameras on the box (world frame: Z up, the box floor centred at the origin)."""


def _renderer(sim: Any, width: int, height: int) -> Any:
    from packseq.sim.engine import _mujoco

    mj = _mujoco()
    try:
        return mj.Renderer(sim.model, height, width)
    except Exception as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError(
            f"cannot render: no OpenGL context ({first}); install libegl1 and libgl1-mesa-dri (MUJOCO_GL=egl) "
            "or libosmesa6 (MUJOCO_GL=osmesa)"
        ) from None


def _camera(view: str) -> Any:
    from packseq.sim.engine import _mujoco

    mj = _mujoco()
    cam = mj.MjvCamera()
    spec = VIEWS[view]
    cam.lookat[:] = spec["lookat"]
    cam.distance = spec["distance"]
    cam.elevation = spec["elevation"]
    cam.azimuth = spec["azimuth"]
    return cam


def render(sim: Any, view: str = "perspective", *, width: int = 480, height: int = 360) -> np.ndarray:
    """One RGB frame ``(height, width, 3)`` of the simulation as it is now."""
    if view not in VIEWS:
        raise InputError(f"unknown view {view!r}; expected one of {', '.join(VIEWS)}")
    r = _renderer(sim, width, height)
    try:
        r.update_scene(sim.data, _camera(view))
        out: np.ndarray = r.render().copy()
        return out
    finally:
        r.close()


def save_image(sim: Any, path: Path, view: str = "perspective", *, width: int = 480, height: int = 360) -> Path:
    """Write one view as a PNG (written whole or not at all)."""
    from packseq.cli._validate import atomic_output

    imageio = require("sim", "imageio", feature="packseq sim --image")
    frame = render(sim, view, width=width, height=height)
    with atomic_output(Path(path)) as tmp:
        imageio.v2.imwrite(tmp, frame, format="png")
    return Path(path)


def png_bytes(sim: Any, view: str = "perspective", *, width: int = 480, height: int = 360) -> bytes:
    """One view as PNG bytes (for pages that embed their images, such as ``packseq report --sim``)."""
    import io

    imageio = require("sim", "imageio", feature="rendering a simulated box")
    buffer = io.BytesIO()
    imageio.v2.imwrite(buffer, render(sim, view, width=width, height=height), format="png")
    return buffer.getvalue()


class Recorder:
    """Frames of an episode: ``Simulator(..., on_step=recorder)`` calls it every settle check."""

    def __init__(self, sim: Any, *, every_s: float = 0.08, width: int = 320, height: int = 240) -> None:
        self.sim = sim
        self.every_s = every_s
        self.frames: list[np.ndarray] = []
        self._next = 0.0
        self._renderer = _renderer(sim, width, height)
        self._camera = _camera("perspective")

    def __call__(self) -> None:
        if self.sim.data.time + 1e-9 < self._next:
            return
        self._next = self.sim.data.time + self.every_s
        self._renderer.update_scene(self.sim.data, self._camera)
        self.frames.append(self._renderer.render().copy())

    def close(self) -> None:
        self._renderer.close()


def save_video(frames: Sequence[np.ndarray], path: Path, *, fps: int = 12) -> Path:
    """Write frames as a GIF or an MP4 (by the suffix)."""
    from packseq.cli._validate import atomic_output

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise InputError(f"--video {path}: expected a .gif or .mp4 file name")
    if not frames:
        raise InputError(f"--video {path}: the episode produced no frames")
    imageio = require("sim", "imageio", feature="packseq sim --video")
    with atomic_output(path) as tmp:
        if suffix == ".gif":
            imageio.v2.mimsave(tmp, list(frames), format="gif", duration=1 / fps, loop=0)
        else:
            try:
                imageio.v2.mimsave(tmp, list(frames), format="FFMPEG", fps=fps, codec="libx264", macro_block_size=8)
            except (ImportError, ValueError, RuntimeError) as exc:
                raise InputError(
                    f"--video {path}: writing MP4 needs imageio-ffmpeg ({exc}); pip install imageio-ffmpeg "
                    "or write a .gif"
                ) from None
    return path
