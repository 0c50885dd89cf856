"""The objects as MuJoCo primitives: inside their bounding boxes, with the attribute file's masses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from packseq.catalogue import CATALOGUE
from packseq.catalogue.attributes import load_attributes
from packseq.data.faces import geometry
from packseq.errors import InputError, UnknownObjectError
from packseq.sim.objects import build_objects, load_obj


def _part_extent(part) -> np.ndarray:
    """Half sizes along the mesh axes of one part (its own bounding box)."""
    s = part.size
    if part.kind in ("box", "ellipsoid"):
        return np.array(s)
    if part.kind == "sphere":
        return np.full(3, s[0])
    out = np.full(3, s[0])
    out[part.axis] = s[1]
    return out


def test_every_object_is_built_and_its_parts_stay_in_its_bounding_box() -> None:
    objects = build_objects(CATALOGUE.keys, {})
    table = load_attributes()
    assert set(objects) == set(CATALOGUE.keys)
    for key, obj in objects.items():
        assert obj.mass_kg == pytest.approx(table[key].mass_g / 1000)
        half = np.asarray(obj.geometry.extents_m) / 2
        centre = np.asarray(obj.geometry.centre_local_m)
        for part in obj.parts:
            lo = np.asarray(part.pos) - _part_extent(part)
            hi = np.asarray(part.pos) + _part_extent(part)
            assert (lo >= centre - half - 1e-9).all() and (hi <= centre + half + 1e-9).all(), (key, part)
        assert 0 < obj.volume_m3 <= float(np.prod(obj.geometry.extents_m)) + 1e-12


def test_shapes_follow_the_attribute_file() -> None:
    objects = build_objects(["005 tomato soup can", "058 golf ball", "013 apple", "003 cracker box", "025 mug"], {})
    assert [p.kind for p in objects["005 tomato soup can"].parts] == ["cylinder"]
    assert [p.kind for p in objects["058 golf ball"].parts] == ["sphere"]
    assert [p.kind for p in objects["013 apple"].parts] == ["ellipsoid"]
    assert [p.kind for p in objects["003 cracker box"].parts] == ["box"]
    assert [p.kind for p in objects["025 mug"].parts] == ["cylinder", "box"]  # the cup and its handle


def test_an_unknown_object_is_refused_by_name() -> None:
    with pytest.raises(UnknownObjectError, match="flux capacitor"):
        build_objects(["flux capacitor"], {})


def _cube(path: Path, size: float = 0.05) -> Path:
    v = [(x, y, z) for x in (0, size) for y in (0, size) for z in (0, size)]
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "f 1 2 3\nf 2 3 4\n"
    path.write_text(text)
    return path


def test_a_mesh_folder_replaces_the_primitives(tmp_path: Path) -> None:
    _cube(tmp_path / "013.obj", 0.07)
    obj = build_objects(["013 apple"], {"013 apple": geometry("013 apple")}, tmp_path)["013 apple"]
    assert obj.parts[0].kind == "mesh" and obj.mesh_file == str(tmp_path / "013.obj")
    assert obj.geometry.extents_m == pytest.approx((0.07, 0.07, 0.07))
    assert obj.volume_m3 == pytest.approx(0.07**3, rel=1e-6)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("v 0 0 0\nv 1 0 0\nf 1 2 1\n", "a solid needs 4"),
        ("v 0 0 0\nv 1 0 zero\n", "three finite numbers"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\n", "flat"),
    ],
)
def test_a_broken_mesh_is_one_clear_error(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "013.obj").write_text(text)
    with pytest.raises(InputError, match=message):
        load_obj(tmp_path / "013.obj")


def test_a_missing_mesh_names_the_file_it_expected(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"013\.obj"):
        build_objects(["013 apple"], {}, tmp_path)
