"""Long-format, typed tables of BoxED for machine-learning tools, and writing them one file per scene.

Four tables, each built per scene as a ``pyarrow.Table`` (the unit of partitioning):

- ``placements``: one row per cleaned placement: pick pose (gripper w.r.t. object), place pose as recorded
  (box-normalised translation, world rotation), the place translation in metres in the box frame, and the
  object's world pose at the first and last sample of its trajectory;
- ``trajectories``: one row per object trajectory sample (world frame);
- ``headset``: one row per headset sample (world frame), for the scenes that have one;
- ``layout``: one row per object on the table at the start (world frame).

Rotations are given as quaternions ``(qx, qy, qz, qw)`` of the 3x3 matrix as stored (rows as in the file,
scalar last, scipy's convention) and, for exactness, as the nine matrix entries ``r00`` .. ``r22``.
See docs/data.md for the layout on disk and DuckDB / Polars / pandas / Hugging Face usage.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M, to_box_metres
from packseq.errors import DataError, InputError

if TYPE_CHECKING:
    import pyarrow as pa

    from packseq.data.dataset import Dataset
    from packseq.data.scene import Scene

__all__ = [
    "ExportResult",
    "box_frame_metres",
    "export_dataset",
    "headset_table",
    "layout_table",
    "parse_what",
    "placements_table",
    "quaternions",
    "table",
    "trajectories_table",
]


TABLES = ("placements", "trajectories", "headset", "layout")
FORMATS = ("parquet", "csv")
BOX_INNER_M = (BOX_WIDTH_M, BOX_LENGTH_M, BOX_HEIGHT_M)
"""Inner width (x), length (z) and height (y) of the BoxED box in metres (/work/shared/reference/object-facts.md)."""
METADATA = "metadata.json"
CARD = "README.md"


def box_frame_metres(normalised: np.ndarray) -> np.ndarray:
    """Place translations ``(n, 3)`` from BoxED's normalised box frame to metres in the box frame.

    Normalised: x (width) and z (length) in [-1, 1] from the centre, y (height) in [0, 1] from the floor.
    Metres: origin at the centre of the box floor, axes as the world's (Unity, Y up); the conversion is
    :func:`packseq.data.boxframe.to_box_metres`, shared with the placement code.
    """
    return to_box_metres(normalised)


def quaternions(rotations: np.ndarray) -> np.ndarray:
    """``(n, 4)`` quaternions ``(x, y, z, w)`` of ``(n, 3, 3)`` matrices (nearest rotation if not orthonormal)."""
    from scipy.spatial.transform import Rotation

    rotations = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    if not len(rotations):
        return np.empty((0, 4))
    quat: np.ndarray = Rotation.from_matrix(rotations).as_quat()
    return quat


def _pose_columns(prefix: str, translations: ArrayLike, rotations: ArrayLike | None) -> dict[str, np.ndarray]:
    t = np.asarray(translations, dtype=np.float64).reshape(-1, 3)
    out = {f"{prefix}x": t[:, 0], f"{prefix}y": t[:, 1], f"{prefix}z": t[:, 2]}
    if rotations is not None:
        r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
        q = quaternions(r)
        out.update({f"{prefix}q{a}": q[:, i] for i, a in enumerate("xyzw")})
        out.update({f"{prefix}r{i}{j}": r[:, i, j] for i in range(3) for j in range(3)})
    return out


def _keys(scene: Scene, n: int) -> dict[str, Any]:
    import pyarrow as pa

    return {
        "scene_name": pa.array([scene.name] * n, pa.string()),
        "participant": np.full(n, scene.participant, dtype=np.int64),
        "scene": np.full(n, scene.scene, dtype=np.int64),
    }


def placements_table(scene: Scene) -> pa.Table:
    """One row per cleaned placement of ``scene`` (reads its trajectories)."""
    import pyarrow as pa

    ps = scene.placements
    n = len(ps)
    trajectories = [p.trajectory for p in ps]
    place = np.array([p.place.translation for p in ps], dtype=np.float64).reshape(-1, 3)
    first, last = [t.translations[0] for t in trajectories], [t.translations[-1] for t in trajectories]
    cols: dict[str, Any] = {
        **_keys(scene, n),
        "step": np.array([p.step for p in ps], dtype=np.int64),
        "event": np.array([p.event for p in ps], dtype=np.int64),
        "object": pa.array([p.object for p in ps], pa.string()),
        "unique_id": pa.array([p.unique_id for p in ps], pa.string()),
        "id": pa.array([p.id for p in ps], pa.string()),
        "replaced": np.array([p.replaced for p in ps], dtype=bool),
        "pick_time_ms": np.array([t.start_ms for t in trajectories], dtype=np.int64),
        "place_time_ms": np.array([t.end_ms for t in trajectories], dtype=np.int64),
        "samples": np.array([len(t) for t in trajectories], dtype=np.int64),
        **_pose_columns("pick_", [p.pick.translation for p in ps], [p.pick.rotation for p in ps]),
        "place_norm_x": place[:, 0],
        "place_norm_y": place[:, 1],
        "place_norm_z": place[:, 2],
        **_pose_columns("place_box_", box_frame_metres(place), [p.place.rotation for p in ps]),
        **_pose_columns("start_world_", first, [t.rotations[0] for t in trajectories]),
        **_pose_columns("end_world_", last, [t.rotations[-1] for t in trajectories]),
    }
    return pa.table(cols)


def trajectories_table(scene: Scene) -> pa.Table:
    """One row per sample of every object trajectory of ``scene`` (world frame)."""
    import pyarrow as pa

    ps = scene.placements
    trajectories = [p.trajectory for p in ps]
    counts = np.array([len(t) for t in trajectories], dtype=np.int64)
    n = int(counts.sum())

    def repeat(values: Sequence[Any]) -> list[Any]:
        return [v for v, c in zip(values, counts, strict=True) for _ in range(c)]

    ts = np.concatenate([t.timestamps_ms for t in trajectories]) if ps else np.empty(0, np.int64)
    tr = np.concatenate([t.translations for t in trajectories]) if ps else np.empty((0, 3))
    rot = np.concatenate([t.rotations for t in trajectories]) if ps else np.empty((0, 3, 3))
    cols: dict[str, Any] = {
        **_keys(scene, n),
        "step": np.repeat(np.array([p.step for p in ps], dtype=np.int64), counts),
        "object": pa.array(repeat([p.object for p in ps]), pa.string()),
        "unique_id": pa.array(repeat([p.unique_id for p in ps]), pa.string()),
        "sample": np.concatenate([np.arange(c, dtype=np.int64) for c in counts]) if ps else np.empty(0, np.int64),
        "time_ms": ts.astype(np.int64),
        **_pose_columns("", tr, rot),
    }
    return pa.table(cols)


def headset_table(scene: Scene) -> pa.Table | None:
    """One row per headset sample (world frame), or ``None`` when the scene has no headset file."""
    import pyarrow as pa

    t = scene.headset_trajectory
    if t is None:
        return None
    n = len(t)
    cols: dict[str, Any] = {
        **_keys(scene, n),
        "sample": np.arange(n, dtype=np.int64),
        "time_ms": np.asarray(t.timestamps_ms, dtype=np.int64),
        **_pose_columns("", t.translations, t.rotations),
    }
    return pa.table(cols)


def layout_table(scene: Scene) -> pa.Table:
    """One row per object on the table at the start (world frame; ids are not the placements' ids)."""
    import pyarrow as pa

    objs = scene.initial
    n = len(objs)
    cols: dict[str, Any] = {
        **_keys(scene, n),
        "index": np.arange(n, dtype=np.int64),
        "name": pa.array([o.name for o in objs], pa.string()),
        "object": pa.array([o.object for o in objs], pa.string()),
        **_pose_columns(
            "",
            np.array([o.pose.translation for o in objs]).reshape(-1, 3),
            np.array([o.pose.rotation for o in objs]).reshape(-1, 3, 3),
        ),
    }
    return pa.table(cols)


BUILDERS: dict[str, Callable[[Scene], Any]] = {
    "placements": placements_table,
    "trajectories": trajectories_table,
    "headset": headset_table,
    "layout": layout_table,
}


def parse_what(what: str | Iterable[str] | None) -> tuple[str, ...]:
    """The table names asked for (comma-separated or a list), checked; all four when ``None``."""
    if what is None:
        return TABLES
    names = [w.strip() for w in (what.split(",") if isinstance(what, str) else what) if w.strip()]
    for name in names:
        if name not in TABLES:
            import difflib

            close = difflib.get_close_matches(name, TABLES, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise InputError(f"--what: unknown table {name!r}, expected some of {', '.join(TABLES)}{hint}")
    if not names:
        raise InputError(f"--what: no table named, expected some of {', '.join(TABLES)}")
    return tuple(dict.fromkeys(names))


def table(ds: Dataset, what: str) -> pa.Table:
    """One table for the whole dataset (scenes concatenated in (participant, scene) order)."""
    import pyarrow as pa

    names = parse_what(what)
    if len(names) != 1:
        raise InputError(f"what: one table at a time, got {what!r}; expected one of {', '.join(TABLES)}")
    name = names[0]
    if name in ("placements", "trajectories"):
        ds = ds.load_trajectories()
    parts = [t for t in (BUILDERS[name](s) for s in ds) if t is not None]
    if not parts:
        return _empty(name)
    return pa.concat_tables(parts)


def _empty(name: str) -> pa.Table:
    """The table's columns with no rows (built from an empty stand-in scene)."""
    from types import SimpleNamespace

    from packseq.data.trajectory import Trajectory

    none = Trajectory(np.empty(0, np.int64), np.empty((0, 3, 3)), np.empty((0, 3)))
    blank = SimpleNamespace(name="", participant=0, scene=0, placements=(), initial=(), headset_trajectory=none)
    return BUILDERS[name](cast("Scene", blank)).slice(0, 0)  # a duck-typed stand-in


@dataclass
class ExportResult:
    """What was written: rows and files per table, scenes left out with the reason, and where."""

    output: Path
    format: str
    rows: dict[str, int] = field(default_factory=dict)
    files: dict[str, int] = field(default_factory=dict)
    bytes: dict[str, int] = field(default_factory=dict)
    skipped: list[dict[str, str]] = field(default_factory=list)
    """``{"scene", "table", "reason"}`` for each scene or table of a scene that could not be exported."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "output": str(self.output),
            "format": self.format,
            "rows": self.rows,
            "files": self.files,
            "bytes": self.bytes,
            "skipped": self.skipped,
        }


def export_dataset(
    ds: Dataset,
    output: str | os.PathLike[str],
    *,
    what: str | Iterable[str] | None = None,
    fmt: str = "parquet",
    skipped: Iterable[tuple[str, str]] = (),
    progress: Callable[[int], None] | None = None,
) -> ExportResult:
    """Write ``output/<table>/<scene>.<fmt>`` for each table asked, plus ``metadata.json`` and a dataset card.

    A scene whose trajectories cannot be read is left out of the tables that need them (and listed in
    the result and in ``metadata.json``); its layout is still written. ``skipped`` adds scenes the caller
    already left out (e.g. ``Dataset.skipped``).
    """
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    names = parse_what(what)
    if fmt not in FORMATS:
        raise InputError(f"--format: unknown format {fmt!r}, expected one of {', '.join(FORMATS)}")
    out = Path(output)
    _prepare(out, names)
    result = ExportResult(out, fmt, {n: 0 for n in names}, {n: 0 for n in names}, {n: 0 for n in names})
    result.skipped.extend({"scene": s, "table": "*", "reason": r} for s, r in skipped)
    for scene in ds:
        for name in names:
            try:
                tab = BUILDERS[name](scene)
            except DataError as exc:
                result.skipped.append({"scene": scene.name, "table": name, "reason": str(exc)})
                continue
            if tab is None:
                continue
            path = out / name / f"{scene.name}.{fmt}"
            try:
                if fmt == "parquet":
                    pq.write_table(tab, path, compression="zstd")
                else:
                    pcsv.write_csv(tab, path)
            except OSError as exc:
                raise InputError(f"{path}: cannot write ({exc.strerror or exc})") from None
            result.rows[name] += tab.num_rows
            result.files[name] += 1
            result.bytes[name] += path.stat().st_size
        if progress is not None:
            progress(1)
    _write_metadata(out, result, names)
    return result


def _prepare(out: Path, names: Sequence[str]) -> None:
    """Create the output folders, or fail in one line naming the folder."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder (a folder export needs a folder)")
    for name in names:
        folder = out / name
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{folder}: cannot create folder ({exc.strerror or exc})") from None
        stale = [p for p in folder.iterdir() if p.suffix in (".parquet", ".csv")]
        if stale:
            raise InputError(f"{folder}: already holds {len(stale)} exported files; choose an empty folder")
        if not os.access(folder, os.W_OK):
            raise InputError(f"{folder}: folder is not writable")


UNITS = {
    "time_ms": "milliseconds since the scene started (BoxED timeStamp)",
    "x, y, z": "metres",
    "place_norm_x, place_norm_y, place_norm_z": "BoxED's normalised box frame: x (width), z (length) in [-1, 1] "
    "from the centre, y (height) in [0, 1] from the floor",
    "qx, qy, qz, qw": "unit quaternion, scalar last, of the 3x3 matrix as stored in BoxED (rows as in the file)",
    "r00 .. r22": "the 3x3 rotation matrix entries as stored, row i, column j",
}
FRAMES = {
    "world": "Unity world frame, Y up (left-handed, as recorded); trajectories, headset, layout, start_world_*, "
    "end_world_*",
    "box": "place_box_*: origin at the centre of the box floor, axes as the world's; translation in metres "
    f"(box inner width x length x height = {BOX_INNER_M[0]} x {BOX_INNER_M[1]} x {BOX_INNER_M[2]} m); "
    "rotation as recorded by BoxED (world frame)",
    "pick": "pick_*: gripper pose w.r.t. the object frame when grasped (metres)",
}


def _write_metadata(out: Path, result: ExportResult, names: Sequence[str]) -> None:
    import orjson

    from packseq import __version__

    meta = {
        "packseq_version": __version__,
        "format": result.format,
        "layout": {n: f"{n}/<scene_name>.{result.format}" for n in names},
        "tables": {n: {"rows": result.rows[n], "files": result.files[n], "bytes": result.bytes[n]} for n in names},
        "units": UNITS,
        "frames": FRAMES,
        "box_inner_m": {"width": BOX_INNER_M[0], "length": BOX_INNER_M[1], "height": BOX_INNER_M[2]},
        "skipped": result.skipped,
    }
    try:
        (out / METADATA).write_bytes(orjson.dumps(meta, option=orjson.OPT_INDENT_2) + b"\n")
        (out / CARD).write_text(_card(names, result.format), encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{out}: cannot write {METADATA} ({exc.strerror or exc})") from None


def _card(names: Sequence[str], fmt: str) -> str:
    """A Hugging Face dataset card: one config per table, so ``load_dataset(DIR, "trajectories")`` works."""
    lines = ["---", "configs:"]
    for i, n in enumerate(names):
        lines += [f"- config_name: {n}", "  data_files:", "  - split: train", f"    path: {n}/*.{fmt}"]
        if i == 0:
            lines.append("  default: true")
    lines += [
        "---",
        "",
        "# BoxED, exported by packseq",
        "",
        "Long-format tables of the BoxED VR packing demonstrations, one file per scene and table.",
        "Units and frames: metadata.json.",
        "",
    ]
    return "\n".join(lines)
