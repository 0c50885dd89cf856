"""A binary cache of parsed trajectories, and of whole-dataset results, in the user's cache folder.

Parsing the JSON trajectories is the slow part of every run. This cache keeps, per scene, the parsed
arrays in one ``.npz`` file next to a manifest of each source file's name, size and ``mtime_ns``; a scene
is served from the cache only if every one of its trajectory files still has exactly that size and mtime
and the arrays' CRC-32 matches. Anything else (a changed file, another packseq cache format, a damaged or
truncated cache file) is a miss: the scene is read from the JSON again and its cache file rewritten.

Derived results (``packseq data stats``) are memoised under a fingerprint of every file of the dataset
(name, size, mtime_ns), the packseq version and the source of the code that computes them.

Folder: ``$PACKSEQ_CACHE``, else ``$XDG_CACHE_HOME/packseq``, else ``~/.cache/packseq``.
``PACKSEQ_NO_CACHE=1`` or the CLI's ``--no-cache`` bypass it. Kept free of numpy at import time, so the
cached ``data stats --json`` answers without loading the scientific stack.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import threading
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from packseq.data.scene import Scene
    from packseq.data.trajectory import Trajectory

__all__ = ["TrajectoryCache", "cache_dir", "dataset_fingerprint", "disabled_by_env", "memo_get", "memo_put"]


FORMAT = 1
"""Bumped whenever the layout of a cache file changes; files of another format are misses."""


def cache_dir() -> Path:
    """The cache folder (not created here)."""
    explicit = os.environ.get("PACKSEQ_CACHE")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "packseq"


def disabled_by_env() -> bool:
    """Whether ``PACKSEQ_NO_CACHE`` asks to bypass the cache."""
    return os.environ.get("PACKSEQ_NO_CACHE", "").strip().lower() not in ("", "0", "false", "no")


def _name(path: Path) -> str:
    return hashlib.blake2b(str(path.resolve()).encode(), digest_size=12).hexdigest()


def _write_atomic(path: Path, data: bytes) -> bool:
    """Write via a temporary file and rename, so a reader never sees half a file; ``False`` if it fails."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(data)
        os.replace(tmp, path)
        return True
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()
        return False


# --- trajectories ----------------------------------------------------------------------------------


class TrajectoryCache:
    """Per-scene cache of object trajectories; counts what happened, for tests and ``--json`` output."""

    def __init__(self, root: Path | None = None) -> None:
        self.root = root if root is not None else cache_dir()
        self.hits = 0
        self.misses = 0
        self.stale = 0
        """Cache files found but not trusted: a source file changed, or another cache format."""
        self.corrupt = 0
        """Cache files that could not be read or failed their checksum (rebuilt)."""
        self.write_errors = 0
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"TrajectoryCache({str(self.root)!r}, {self.counts()})"

    def _bump(self, counter: str) -> None:
        with self._lock:
            setattr(self, counter, getattr(self, counter) + 1)

    def path(self, scene: Scene) -> Path:
        return self.root / "trajectories" / f"{scene.name}-{_name(scene.path)}.npz"

    @staticmethod
    def fingerprint(scene: Scene) -> list[list[Any]] | None:
        """``[name, size, mtime_ns]`` of each placement's trajectory file, or ``None`` if one cannot be stat'ed."""
        out: list[list[Any]] = []
        for p in scene.placements:
            try:
                st = os.stat(p.trajectory_path)
            except OSError:
                return None
            out.append([p.trajectory_path.name, st.st_size, st.st_mtime_ns])
        return out

    def load(self, scene: Scene, fingerprint: list[list[Any]] | None) -> list[Trajectory] | None:
        """The scene's trajectories (one per placement, in order) if the cache file matches, else ``None``."""
        import numpy as np

        path = self.path(scene)
        if fingerprint is None or not path.exists():
            self._bump("misses")
            return None
        try:
            import orjson

            with np.load(path, allow_pickle=False) as z:
                manifest = orjson.loads(z["manifest"].tobytes())
                if manifest.get("format") != FORMAT or manifest.get("files") != fingerprint:
                    self._bump("stale")
                    return None
                ts, rot, tr, counts = z["ts"], z["rot"], z["tr"], z["counts"]
            if manifest.get("crc") != _crc(ts, rot, tr, counts) or int(counts.sum()) != len(ts):
                raise ValueError("checksum mismatch")
            if rot.shape != (len(ts), 3, 3) or tr.shape != (len(ts), 3) or len(counts) != len(scene.placements):
                raise ValueError("shape mismatch")
        except Exception:  # any damage at all: never trust it, rebuild
            self._bump("corrupt")
            with contextlib.suppress(OSError):
                path.unlink()
            return None
        from packseq.data.trajectory import Trajectory

        for arr in (ts, rot, tr):
            arr.flags.writeable = False
        bounds = np.concatenate([[0], np.cumsum(counts)])
        self._bump("hits")
        return [
            Trajectory(ts[a:b], rot[a:b], tr[a:b], p.trajectory_path)
            for p, a, b in zip(scene.placements, bounds[:-1], bounds[1:], strict=True)
        ]

    def store(self, scene: Scene, fingerprint: list[list[Any]] | None, trajectories: Sequence[Trajectory]) -> None:
        """Write the scene's cache file (``fingerprint`` taken before the files were read)."""
        import io

        import numpy as np
        import orjson

        if fingerprint is None or not trajectories:
            return
        ts = np.concatenate([t.timestamps_ms for t in trajectories]).astype(np.int64)
        rot = np.ascontiguousarray(np.concatenate([t.rotations for t in trajectories]), dtype=np.float64)
        tr = np.ascontiguousarray(np.concatenate([t.translations for t in trajectories]), dtype=np.float64)
        counts = np.array([len(t) for t in trajectories], dtype=np.int64)
        manifest = {"format": FORMAT, "scene": str(scene.path), "files": fingerprint, "crc": _crc(ts, rot, tr, counts)}
        buf = io.BytesIO()
        np.savez(buf, ts=ts, rot=rot, tr=tr, counts=counts, manifest=np.frombuffer(orjson.dumps(manifest), np.uint8))
        if not _write_atomic(self.path(scene), buf.getvalue()):
            self._bump("write_errors")

    def counts(self) -> dict[str, int]:
        return {
            "hits": self.hits,
            "misses": self.misses,
            "stale": self.stale,
            "corrupt": self.corrupt,
            "write_errors": self.write_errors,
        }


def _crc(*arrays: Any) -> int:
    crc = 0
    for a in arrays:
        crc = zlib.crc32(memoryview(a).cast("B"), crc)
    return crc


# --- whole-dataset results -------------------------------------------------------------------------

_CODE = (
    "catalogue/objects.py",
    "data/stats.py",
    "data/reader.py",
    "data/trajectory.py",
    "data/dataset.py",
    "data/scene.py",
)
"""Sources whose change must invalidate memoised results (the loader and the statistics)."""


def dataset_fingerprint(root: Path, *, extra: str = "") -> str | None:
    """A digest of every entry under ``root`` (name, size, mtime_ns, one level of scene folders) and of the code.

    ``None`` when the folder cannot be listed (the caller then computes without the memo).
    """
    from packseq import __version__

    h = hashlib.blake2b(digest_size=20)
    h.update(f"{FORMAT}\0{__version__}\0{extra}\0".encode())
    package = Path(__file__).resolve().parents[1]
    for rel in _CODE:
        with contextlib.suppress(OSError):
            h.update((package / rel).read_bytes())
    try:
        entries = sorted(os.scandir(root), key=lambda e: e.name)
        for e in entries:
            st = e.stat()
            h.update(f"{e.name}\0{e.is_dir()}\0{st.st_size if not e.is_dir() else 0}\n".encode())
            if e.is_dir():
                for f in sorted(os.scandir(e.path), key=lambda f: f.name):
                    fs = f.stat()
                    h.update(f"{e.name}/{f.name}\0{fs.st_size}\0{fs.st_mtime_ns}\n".encode())
    except OSError:
        return None
    return h.hexdigest()


def _memo_path(kind: str, root: Path, options: str) -> Path:
    return cache_dir() / "results" / f"{kind}-{_name(root)}-{options}.json"


def memo_get(kind: str, root: Path, options: str, fingerprint: str | None) -> bytes | None:
    """The stored result bytes if they were stored under exactly this fingerprint, else ``None``."""
    if fingerprint is None:
        return None
    path = _memo_path(kind, root, options)
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    head, sep, body = raw.partition(b"\n")
    if not sep:
        return None
    parts = head.split(b" ")
    if len(parts) != 3 or parts[0] != fingerprint.encode():
        return None
    try:
        if int(parts[1]) != len(body) or int(parts[2]) != zlib.crc32(body):
            raise ValueError
    except ValueError:
        with contextlib.suppress(OSError):
            path.unlink()
        return None
    return body


def memo_put(kind: str, root: Path, options: str, fingerprint: str | None, body: bytes) -> None:
    """Store ``body`` under ``fingerprint`` (silently does nothing if the cache folder is not writable)."""
    if fingerprint is None:
        return
    head = f"{fingerprint} {len(body)} {zlib.crc32(body)}\n".encode()
    _write_atomic(_memo_path(kind, root, options), head + body)
