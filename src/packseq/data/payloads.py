"""Reading every optional payload of a scene, for ``packseq data check``.

Opening a dataset reads the event files; ``load_trajectories`` reads the object trajectories. A scene's
headset trajectory (``main_camera_trajectory.json``) and top-down image (``top-down.png``) are read only
when something asks for them, so a truncated or corrupt one would pass unnoticed until a figure or the
viewer needs it. :func:`unreadable_payloads` reads both for every scene. The image is decoded with Pillow
when the ``plots`` extra is installed; without it, its PNG structure is checked instead: the signature,
every chunk's length and CRC, an ``IHDR`` first and an ``IEND`` last, and image data that decompresses.
"""

from __future__ import annotations

import importlib.util
import struct
import zlib
from collections.abc import Iterable
from pathlib import Path

from packseq.data import layout
from packseq.data.dataset import SkippedScene
from packseq.data.scene import Scene
from packseq.data.validate import read_bytes
from packseq.errors import DataError

__all__ = ["check_png", "unreadable_payloads"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def unreadable_payloads(scenes: Iterable[Scene], *, headset: bool = True) -> list[SkippedScene]:
    """One entry per scene whose headset trajectory (if ``headset``) or top-down image cannot be read."""
    decode = importlib.util.find_spec("PIL") is not None
    out: list[SkippedScene] = []
    for scene in scenes:
        try:
            if headset and scene.has_headset:
                _ = scene.headset_trajectory
            if scene.has_image:
                if decode:
                    _ = scene.image
                else:
                    check_png(scene.path / layout.IMAGE)
        except DataError as exc:
            out.append(SkippedScene(scene.name, str(exc)))
    return out


def check_png(path: Path) -> None:
    """Raise :class:`DataError` unless ``path`` is a structurally complete PNG (see the module docstring)."""
    data = read_bytes(path)
    if not data.startswith(_PNG_SIGNATURE):
        raise DataError("not a PNG image (no PNG signature)", path=path)
    at, kinds, idat = len(_PNG_SIGNATURE), [], []
    while at < len(data):
        if at + 12 > len(data):
            raise DataError(f"truncated PNG image (a chunk header is cut at byte {at})", path=path)
        (length,), kind = struct.unpack(">I", data[at : at + 4]), data[at + 4 : at + 8]
        body = data[at + 8 : at + 8 + length]
        crc = data[at + 8 + length : at + 12 + length]
        if len(body) != length or len(crc) != 4:
            raise DataError(f"truncated PNG image (chunk {kind!r} at byte {at} is cut short)", path=path)
        if zlib.crc32(kind + body) != struct.unpack(">I", crc)[0]:
            raise DataError(f"corrupt PNG image (chunk {kind!r} at byte {at} fails its CRC)", path=path)
        kinds.append(kind)
        if kind == b"IDAT":
            idat.append(body)
        at += 12 + length
        if kind == b"IEND":
            break
    if not kinds or kinds[0] != b"IHDR" or kinds[-1] != b"IEND":
        raise DataError("truncated PNG image (no IHDR first or no IEND last)", path=path)
    try:
        decompressor = zlib.decompressobj()
        decompressor.decompress(b"".join(idat), 256 * 2**20)
        if not decompressor.eof and not decompressor.unconsumed_tail:
            raise DataError("corrupt PNG image (the image data ends early)", path=path)
    except zlib.error as exc:
        raise DataError(f"corrupt PNG image (image data: {exc})", path=path) from None
