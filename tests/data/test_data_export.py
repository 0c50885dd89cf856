"""``packseq data export -o DIR``: long-format tables per scene, read back by DuckDB, pandas and HF datasets."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from packseq.cli.main import main
from packseq.data import Dataset, layout
from packseq.data.export import BOX_INNER_M, TABLES, box_frame_metres, quaternions
from tests.fixtures.factories import write_dataset, write_scene


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def root(tmp_path: Path) -> Path:
    root = write_dataset(tmp_path / "boxed", participants=2, scenes_per_participant=2, seed=7)
    write_scene(root, 5, 1, order=("003 cracker box", "017 orange", "017 orange"), with_headset=True, replace=[0])
    return root


def test_folder_export_writes_one_file_per_scene_and_table(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "export"
    code, stdout, _ = run(capsys, "data", "export", str(root), "-o", str(out), "--json")
    assert code == 0, stdout
    result = json.loads(stdout)
    ds = Dataset.open(root).load_trajectories()
    names = sorted(s.name for s in ds)
    for table in ("placements", "trajectories", "layout"):
        assert sorted(p.stem for p in (out / table).glob("*.parquet")) == names
    assert [p.stem for p in (out / "headset").glob("*.parquet")] == ["p5_s1"]
    assert result["rows"]["placements"] == sum(len(s) for s in ds)
    assert result["rows"]["trajectories"] == sum(len(p.trajectory) for s in ds for p in s)
    assert result["rows"]["layout"] == sum(len(s.initial) for s in ds)
    assert result["rows"]["headset"] == len(ds["p5_s1"].headset_trajectory)
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["packseq_version"] and set(meta["frames"]) >= {"world", "box", "pick"} and "time_ms" in meta["units"]
    assert meta["tables"]["trajectories"]["rows"] == result["rows"]["trajectories"]


def test_duckdb_reads_the_export_as_one_table_that_matches_the_files(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    duckdb = pytest.importorskip("duckdb")
    out = tmp_path / "export"
    assert run(capsys, "data", "export", str(root), "-o", str(out))[0] == 0
    scene = Dataset.open(root)["p5_s1"]
    orange = next(p for p in scene if p.object == "017 orange")
    rows = duckdb.sql(
        f"select time_ms, x, y, z, qx, qy, qz, qw from read_parquet('{out}/trajectories/*.parquet') "
        f"where scene_name = 'p5_s1' and unique_id = '{orange.unique_id}' order by sample"
    ).fetchnumpy()
    t = orange.trajectory
    assert np.array_equal(rows["time_ms"], t.timestamps_ms)
    assert np.array_equal(np.column_stack([rows["x"], rows["y"], rows["z"]]), t.translations)
    q = np.column_stack([rows[k] for k in ("qx", "qy", "qz", "qw")])
    assert np.allclose(np.abs(np.sum(q * quaternions(t.rotations), axis=1)), 1.0)
    (n_scenes,) = duckdb.sql(
        f"select count(distinct scene_name) from read_parquet('{out}/layout/*.parquet')"
    ).fetchall()[0]
    assert n_scenes == len(Dataset.open(root))


def test_placements_carry_pick_place_and_box_frame(root: Path) -> None:
    ds = Dataset.open(root).load_trajectories()
    frame = ds.to_frame(what="placements")
    scene = ds["p5_s1"]
    rows = frame[frame["scene_name"] == "p5_s1"].sort_values("step")
    assert list(rows["object"]) == list(scene.order)
    assert list(rows["replaced"]) == [p.replaced for p in scene]
    for (_, row), p in zip(rows.iterrows(), scene, strict=True):
        norm = p.place.translation
        assert (row.place_norm_x, row.place_norm_y, row.place_norm_z) == tuple(norm)
        assert row.place_box_x == pytest.approx(norm[0] * BOX_INNER_M[0] / 2)
        assert row.place_box_y == pytest.approx(norm[1] * BOX_INNER_M[2])
        assert row.place_box_z == pytest.approx(norm[2] * BOX_INNER_M[1] / 2)
        assert np.array_equal([row.pick_x, row.pick_y, row.pick_z], p.pick.translation)
        assert row.pick_r12 == p.pick.rotation[1, 2]
        assert np.array_equal([row.end_world_x, row.end_world_y, row.end_world_z], p.trajectory.translations[-1])
        assert row.pick_time_ms == p.trajectory.start_ms and row.place_time_ms == p.trajectory.end_ms


def test_box_frame_corners() -> None:
    corners = box_frame_metres(np.array([[-1.0, 0.0, -1.0], [1.0, 1.0, 1.0]]))
    w, length, h = BOX_INNER_M
    assert np.allclose(corners, [[-w / 2, 0, -length / 2], [w / 2, h, length / 2]])


def test_to_frame_default_is_unchanged_and_what_matches_the_export(root: Path, tmp_path: Path) -> None:
    ds = Dataset.open(root).load_trajectories()
    assert list(ds.to_frame().columns)[:3] == ["participant", "scene", "step"] and len(ds.to_frame().columns) == 12
    from packseq.data.export import export_dataset

    export_dataset(ds, tmp_path / "e")
    for what in TABLES:
        mine = ds.to_frame(what=what).reset_index(drop=True)
        back = pd.concat(
            [pd.read_parquet(p) for p in sorted((tmp_path / "e" / what).glob("*.parquet"), key=_scene_key)],
            ignore_index=True,
        )
        pd.testing.assert_frame_equal(mine, back, check_dtype=False)


def _scene_key(path: Path) -> tuple[int, int]:
    key = layout.parse_scene_name(path.stem)
    assert key is not None
    return key


def test_headset_table_is_empty_with_columns_when_no_scene_has_one(tmp_path: Path) -> None:
    root = write_dataset(tmp_path / "b", participants=1, scenes_per_participant=2)
    frame = Dataset.open(root).to_frame(what="headset")
    assert len(frame) == 0 and {"scene_name", "time_ms", "x", "qw"} <= set(frame.columns)


def test_hugging_face_datasets_loads_each_table_offline(
    root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    datasets = pytest.importorskip("datasets")
    monkeypatch.setenv("HF_DATASETS_OFFLINE", "1")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    out = tmp_path / "export"
    assert run(capsys, "data", "export", str(root), "-o", str(out), "--json")[0] == 0
    rows = json.loads((out / "metadata.json").read_text())
    loaded = datasets.load_dataset("parquet", data_dir=str(out / "trajectories"), cache_dir=str(tmp_path / "hfc"))
    assert loaded["train"].num_rows == rows["tables"]["trajectories"]["rows"]
    layout_split = datasets.load_dataset(str(out), "layout", cache_dir=str(tmp_path / "hfc"))["train"]
    assert layout_split.num_rows == rows["tables"]["layout"]["rows"]
    assert "scene_name" in layout_split.column_names


def test_what_selects_tables_and_a_file_takes_one(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "only"
    assert run(capsys, "data", "export", str(root), "-o", str(out), "--what", "layout,headset")[0] == 0
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["headset", "layout"]
    code, _, err = run(capsys, "data", "export", str(root), "-o", str(tmp_path / "x"), "--what", "trajectory")
    assert code == 1 and "did you mean 'trajectories'" in err and len(err.strip().splitlines()) == 1
    one = tmp_path / "traj.parquet"
    assert run(capsys, "data", "export", str(root), "-o", str(one), "--what", "trajectories")[0] == 0
    assert len(pd.read_parquet(one)) == sum(len(p.trajectory) for s in Dataset.open(root) for p in s)
    code, _, err = run(capsys, "data", "export", str(root), "-o", str(tmp_path / "two.csv"), "--what", "layout,headset")
    assert code == 1 and "one table" in err


def test_unwritable_output_is_one_line(root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    code, _, err = run(capsys, "data", "export", str(root), "-o", str(blocker / "out"))
    assert code == 1 and "cannot create folder" in err and len(err.strip().splitlines()) == 1
    if os.geteuid() != 0:  # root can write anywhere
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        try:
            code, _, err = run(capsys, "data", "export", str(root), "-o", str(locked / "out"))
        finally:
            locked.chmod(0o700)
        assert code == 1 and "cannot create folder" in err and len(err.strip().splitlines()) == 1


def test_a_truncated_trajectory_leaves_the_rest_exported(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_scene(root, 9, 1, broken="truncated_trajectory")
    out = tmp_path / "export"
    code, stdout, _ = run(capsys, "data", "export", str(root), "-o", str(out), "--json")
    assert code == 1
    result = json.loads(stdout)
    assert {(s["scene"], s["table"]) for s in result["skipped"]} == {("p9_s1", "placements"), ("p9_s1", "trajectories")}
    assert (out / "layout" / "p9_s1.parquet").exists() and not (out / "trajectories" / "p9_s1.parquet").exists()
    assert len(list((out / "trajectories").glob("*.parquet"))) == len(Dataset.open(root)) - 1
    code, stdout, _ = run(capsys, "data", "export", str(root), "-o", str(tmp_path / "e2"), "--json", "--skip-invalid")
    assert code == 0 and [s["scene"] for s in json.loads(stdout)["skipped"]] == ["p9_s1"]


@pytest.mark.realdata
def test_real_export_of_a_few_scenes_matches_the_loader(boxed_root: Path, tmp_path: Path) -> None:
    duckdb = pytest.importorskip("duckdb")
    from packseq.data.export import export_dataset

    ds = Dataset.open(boxed_root)
    some = ds.filter(lambda s: s.has_headset or s.participant == ds.scenes[0].participant).load_trajectories()
    result = export_dataset(some, tmp_path / "e")
    for what, expected in (
        ("placements", sum(len(s) for s in some)),
        ("trajectories", sum(len(p.trajectory) for s in some for p in s)),
        ("headset", sum(len(s.headset_trajectory) for s in some if s.has_headset)),
        ("layout", sum(len(s.initial) for s in some)),
    ):
        (n,) = duckdb.sql(f"select count(*) from read_parquet('{tmp_path}/e/{what}/*.parquet')").fetchall()[0]
        assert n == expected == result.rows[what], what
    lo, hi = duckdb.sql(
        f"select min(time_ms), max(time_ms) from read_parquet('{tmp_path}/e/trajectories/*.parquet')"
    ).fetchall()[0]
    assert lo == min(s.start_ms for s in some) and hi == max(s.end_ms for s in some)
