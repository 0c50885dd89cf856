"""The binary trajectory cache and the memoised ``data stats``: never a different result, never trusted stale."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from packseq.cli.fast import cached_stats
from packseq.cli.main import main
from packseq.data import Dataset
from packseq.data.cache import TrajectoryCache, cache_dir, dataset_fingerprint
from tests.fixtures.factories import write_dataset, write_scene


@pytest.fixture
def root(tmp_path: Path) -> Path:
    return write_dataset(tmp_path / "boxed", participants=2, scenes_per_participant=3, seed=11)


def assert_same_trajectories(a: Dataset, b: Dataset) -> None:
    assert [s.name for s in a] == [s.name for s in b]
    for sa, sb in zip(a, b, strict=True):
        assert len(sa) == len(sb)
        for pa, pb in zip(sa, sb, strict=True):
            ta, tb = pa.trajectory, pb.trajectory
            assert ta.path == tb.path
            for field in ("timestamps_ms", "rotations", "translations"):
                x, y = getattr(ta, field), getattr(tb, field)
                assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), (pa, field)
                assert not y.flags.writeable


def test_cached_load_equals_uncached_field_by_field(root: Path, tmp_path: Path) -> None:
    cache = TrajectoryCache(tmp_path / "c")
    plain = Dataset.open(root).load_trajectories()
    filling = Dataset.open(root).load_trajectories(cache=cache)
    assert cache.hits == 0 and cache.misses == len(plain)
    served = Dataset.open(root).load_trajectories(cache=cache, workers=1)
    assert cache.hits == len(plain)
    assert_same_trajectories(plain, filling)
    assert_same_trajectories(plain, served)


def test_a_changed_file_is_not_served_from_the_cache(root: Path, tmp_path: Path) -> None:
    cache = TrajectoryCache(tmp_path / "c")
    Dataset.open(root).load_trajectories(cache=cache)
    placement = Dataset.open(root)["p1_s1"].placements[0]
    samples = json.loads(placement.trajectory_path.read_text())
    samples[0]["translation"] = [9.0, 9.0, 9.0]
    placement.trajectory_path.write_text(json.dumps(samples, indent=2).replace("e-0", "E-0"))
    os.utime(placement.trajectory_path, ns=(1, 1))  # even a different mtime alone must invalidate
    again = Dataset.open(root).load_trajectories(cache=cache, workers=1)
    assert cache.stale == 1
    assert np.array_equal(again["p1_s1"].placements[0].trajectory.translations[0], [9.0, 9.0, 9.0])
    assert_same_trajectories(Dataset.open(root).load_trajectories(), again)
    Dataset.open(root).load_trajectories(cache=cache, workers=1)
    assert cache.hits == len(again) - 1 + len(again)  # rebuilt, then served


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty"])
def test_a_corrupted_cache_file_is_detected_and_rebuilt(root: Path, tmp_path: Path, damage: str) -> None:
    cache = TrajectoryCache(tmp_path / "c")
    plain = Dataset.open(root).load_trajectories()
    Dataset.open(root).load_trajectories(cache=cache)
    target = cache.path(plain["p2_s2"])
    raw = bytearray(target.read_bytes())
    if damage == "truncate":
        target.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":  # one byte inside the arrays: only the checksum can see it
        raw[len(raw) // 3] ^= 0x01
        target.write_bytes(bytes(raw))
    elif damage == "garbage":
        target.write_bytes(b"not a cache file at all")
    else:
        target.write_bytes(b"")
    again = Dataset.open(root).load_trajectories(cache=cache, workers=1)
    assert cache.corrupt + cache.stale == 1
    assert_same_trajectories(plain, again)
    assert target.exists()  # rewritten
    Dataset.open(root).load_trajectories(cache=TrajectoryCache(tmp_path / "c"), workers=1)
    assert_same_trajectories(plain, Dataset.open(root).load_trajectories(cache=TrajectoryCache(tmp_path / "c")))


def test_cache_folder_follows_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("PACKSEQ_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "packseq"
    monkeypatch.setenv("PACKSEQ_CACHE", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_no_cache_writes_nothing(
    root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("PACKSEQ_CACHE", str(tmp_path / "c"))
    assert run(capsys, "data", "stats", str(root), "--json", "--no-cache")[0] == 0
    assert not (tmp_path / "c").exists()
    assert cached_stats(["data", "stats", str(root), "--json"]) is None


def test_second_stats_is_answered_from_the_memo_and_is_identical(
    root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("PACKSEQ_CACHE", str(tmp_path / "c"))
    _, uncached, _ = run(capsys, "data", "stats", str(root), "--json", "--no-cache")
    assert cached_stats(["data", "stats", str(root), "--json"]) is None
    _, first, _ = run(capsys, "data", "stats", str(root), "--json")
    assert list((tmp_path / "c" / "trajectories").glob("*.npz"))
    fast = cached_stats(["data", "stats", "--json", str(root)])
    assert fast is not None and fast.decode() == first == uncached
    _, second, _ = run(capsys, "data", "stats", str(root), "--json")  # through the full CLI, from the memo
    assert second == uncached
    _, table, _ = run(capsys, "data", "stats", str(root))
    assert "BoxED statistics" in table
    # a new scene changes the fingerprint: the memo is not trusted and the figures change
    write_scene(root, 8, 1, order=("003 cracker box", "013 apple"))
    assert cached_stats(["data", "stats", str(root), "--json"]) is None
    _, third, _ = run(capsys, "data", "stats", str(root), "--json")
    assert json.loads(third)["scenes"] == json.loads(first)["scenes"] + 1
    # --skip-invalid is its own memo entry
    assert cached_stats(["data", "stats", str(root), "--json", "--skip-invalid"]) is None


def test_a_damaged_memo_is_not_trusted(
    root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("PACKSEQ_CACHE", str(tmp_path / "c"))
    _, first, _ = run(capsys, "data", "stats", str(root), "--json")
    for memo in (tmp_path / "c" / "results").glob("*.json"):
        raw = memo.read_bytes()
        memo.write_bytes(raw[:-5] + b"12345")
    assert cached_stats(["data", "stats", str(root), "--json"]) is None
    assert run(capsys, "data", "stats", str(root), "--json")[1] == first


def test_fingerprint_sees_a_touched_file(root: Path) -> None:
    before = dataset_fingerprint(root)
    assert before == dataset_fingerprint(root)
    file = next((root / "p1_s2").glob("*_trajectory.json"))
    st = file.stat()
    os.utime(file, ns=(st.st_atime_ns, st.st_mtime_ns + 1))
    assert dataset_fingerprint(root) != before


@pytest.mark.realdata
def test_real_data_cached_equals_uncached(boxed_root: Path, tmp_path: Path) -> None:
    ds = Dataset.open(boxed_root)
    some = ds.filter(lambda s: s.participant in {p.participant for p in ds.participants[::7]})
    plain = some.load_trajectories()
    cache = TrajectoryCache(tmp_path / "c")
    Dataset.open(boxed_root).filter(lambda s: s.key in {x.key for x in some}).load_trajectories(cache=cache)
    served = Dataset.open(boxed_root).filter(lambda s: s.key in {x.key for x in some}).load_trajectories(cache=cache)
    assert cache.hits == len(some) and cache.corrupt == cache.stale == 0
    assert_same_trajectories(plain, served)


def test_python_m_packseq_answers_the_second_run_from_the_memo(root: Path, tmp_path: Path) -> None:
    import subprocess
    import sys

    src = str(Path(__file__).resolve().parents[2] / "src")
    env = dict(os.environ, PACKSEQ_CACHE=str(tmp_path / "c"), PYTHONPATH=src)
    env.pop("PACKSEQ_NO_CACHE", None)
    argv = [sys.executable, "-X", "importtime", "-m", "packseq", "data", "stats", str(root), "--json"]
    first = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    second = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    assert first.stdout == second.stdout and json.loads(second.stdout)["scenes"] == 6
    assert "typer" in first.stderr and "typer" not in second.stderr  # the second never loaded the CLI
    assert "numpy" not in second.stderr
