"""Fitted object sizes against the walls: an object cannot reach further along a box axis than the box allows.

For one orientation (the recorded rotation within 15 degrees of one of the 24 axis-aligned ones), the origins
of an object's placements range over at most the inner size minus the object's size along that box axis. So
``inner size - (98th - 2nd percentile of the origins)`` bounds the size of the mesh axis lying along it, with
no use of the fitted sizes or origins. The listed order of the attribute file put the cracker box's 66 mm side
on its 158 mm mesh axis (and likewise the sugar box, banana and bread): this test catches such a turn.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from packseq.data import Dataset
from packseq.data.boxframe import BOX_LENGTH_M, BOX_WIDTH_M, rotation_in_box, to_box_metres
from packseq.data.faces import fit_geometries

pytestmark = pytest.mark.realdata

MIN_PLACEMENTS = 12
SLACK_M = 0.02
"""Release poses may press into a wall by a few mm, and judged sizes are good to about 2 cm: the judged 190 mm
toothbrush is 18 mm over its bound of 172 mm on the shared copy. A 90 degree turn is off by 5-9 cm."""


def _axis_rotations() -> list[np.ndarray]:
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for row, (col, sign) in enumerate(zip(perm, signs, strict=True)):
                m[row, col] = sign
            if np.linalg.det(m) > 0:
                out.append(m)
    return out


def test_no_fitted_size_reaches_further_than_the_walls_allow(boxed_root: Path) -> None:
    scenes = [s for s in Dataset.open(boxed_root, skip_invalid=True) if s.placements]
    geometries = fit_geometries(scenes)
    rotations = _axis_rotations()
    origins: dict[tuple[str, int], list[np.ndarray]] = defaultdict(list)
    for scene in scenes:
        for p in scene.placements:
            r = rotation_in_box(p.place.rotation)
            fits = [float(np.trace(m.T @ r)) for m in rotations]
            k = int(np.argmax(fits))
            if np.degrees(np.arccos(np.clip((fits[k] - 1) / 2, -1, 1))) < 15:
                origins[(p.object, k)].append(to_box_metres(p.place.translation))
    checked, too_large = 0, []
    for (key, k), items in origins.items():
        if len(items) < MIN_PLACEMENTS:
            continue
        v = np.array(items)
        for box_axis, inner in ((0, BOX_WIDTH_M), (2, BOX_LENGTH_M)):
            mesh_axis = int(np.argmax(np.abs(rotations[k][box_axis])))
            bound = inner - float(np.quantile(v[:, box_axis], 0.98) - np.quantile(v[:, box_axis], 0.02))
            size = geometries[key].extents_m[mesh_axis]
            checked += 1
            if size > bound + SLACK_M:
                too_large.append((key, mesh_axis, round(size * 1000), round(bound * 1000)))
    assert checked >= 20
    assert not too_large, f"(object, mesh axis, fitted mm, at most mm): {too_large}"
