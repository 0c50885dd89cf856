"""The flat table view of a dataset: one row per cleaned placement."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:
    import pandas as pd
    from pandas import DataFrame

    from packseq.data.dataset import Dataset

__all__ = ["to_frame"]

COLUMNS = (
    "participant",
    "scene",
    "step",
    "object",
    "unique_id",
    "replaced",
    "place_x",
    "place_y",
    "place_z",
    "traj_start_ms",
    "traj_end_ms",
    "traj_samples",
)


def to_frame(ds: Dataset) -> pd.DataFrame:
    """Build the DataFrame (trajectories are read in parallel first)."""
    from packseq._extras import require

    pd = require("data", "pandas", feature="the table view (to_frame, export)")

    ds = ds.load_trajectories()
    rows = [p for s in ds for p in s.placements]
    keys = [(s.participant, s.scene) for s in ds for _ in s.placements]
    place = np.array([p.place.translation for p in rows]).reshape(-1, 3)
    trajectories = [p.trajectory for p in rows]
    frame = pd.DataFrame(
        {
            "participant": np.array([k[0] for k in keys], dtype=np.int64),
            "scene": np.array([k[1] for k in keys], dtype=np.int64),
            "step": np.array([p.step for p in rows], dtype=np.int64),
            "object": pd.Series([p.object for p in rows], dtype="string"),
            "unique_id": pd.Series([p.unique_id for p in rows], dtype="string"),
            "replaced": np.array([p.replaced for p in rows], dtype=bool),
            "place_x": place[:, 0],
            "place_y": place[:, 1],
            "place_z": place[:, 2],
            "traj_start_ms": np.array([t.start_ms for t in trajectories], dtype=np.int64),
            "traj_end_ms": np.array([t.end_ms for t in trajectories], dtype=np.int64),
            "traj_samples": np.array([len(t) for t in trajectories], dtype=np.int64),
        },
        columns=list(COLUMNS),
    )
    return cast("DataFrame", frame)  # `require` returns an untyped module
