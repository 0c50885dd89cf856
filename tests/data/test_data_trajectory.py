"""Trajectory reading: the fast batched path agrees with the strict orjson path, and falls back safely."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import packseq.data.trajectory as tj
from packseq.errors import DataError


def rotation(q: tuple[float, float, float, float]) -> list[list[float]]:
    w, x, y, z = np.array(q) / np.linalg.norm(q)
    m = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return [[float(np.float32(v)) for v in row] for row in m]


def samples(n: int, seed: int = 0, t0: int = 100) -> list[dict]:
    rng = np.random.default_rng(seed)
    stamps = t0 + np.cumsum(rng.integers(0, 80, n))
    return [
        {
            "timeStamp": int(t),
            "rotation": rotation(tuple(rng.normal(size=4))),
            "translation": [float(v) for v in rng.normal(scale=2, size=3)],
        }
        for t in stamps
    ]


def unity(data: object) -> str:
    """The exporter's layout: json indent 2 and upper-case exponents."""
    return json.dumps(data, indent=2).replace("e-", "E-").replace("e+", "E+")


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def same(a: tj.Trajectory, b: tj.Trajectory) -> bool:
    return (
        np.array_equal(a.timestamps_ms, b.timestamps_ms)
        and np.array_equal(a.rotations, b.rotations)
        and np.array_equal(a.translations, b.translations)
    )


def test_layout_constants_match_the_exporters_layout() -> None:
    # the bytes the fast path deletes (all but number characters, commas and the '{' of each sample)
    def deleted(n: int) -> int:
        text = unity(samples(n)).encode()
        return sum(1 for c in text if c not in b"0123456789.-+E,{")

    one, two = deleted(1), deleted(2)
    assert two - one == tj.LAYOUT_BYTES_PER_SAMPLE
    assert one == tj.LAYOUT_BYTES_PER_SAMPLE + tj.LAYOUT_BYTES_PER_FILE


def test_fast_path_is_taken_for_exporter_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    paths = [write(tmp_path / f"{i}.json", unity(samples(5 + i, seed=i))) for i in range(6)]
    strict_calls: list[Path] = []
    real = tj.read_trajectory_strict
    monkeypatch.setattr(tj, "read_trajectory_strict", lambda p: strict_calls.append(p) or real(p))
    results = tj.read_trajectories(paths)
    assert strict_calls == []
    for path, result in zip(paths, results, strict=True):
        assert isinstance(result, tj.Trajectory) and same(result, real(path)) and result.path == path


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    n=st.integers(1, 25),
    seed=st.integers(0, 10_000),
    scale=st.sampled_from([1e-9, 1e-5, 1.0, 1e4]),
)
def test_fast_equals_strict_on_random_trajectories(tmp_path: Path, n: int, seed: int, scale: float) -> None:
    data = samples(n, seed)
    for s in data:
        s["translation"] = [v * scale for v in s["translation"]]
    path = write(tmp_path / "t.json", unity(data))
    (fast,) = tj.read_trajectories([path])
    assert isinstance(fast, tj.Trajectory)
    assert same(fast, tj.read_trajectory_strict(path))
    assert np.array_equal(fast.translations, np.array([s["translation"] for s in data]))
    assert fast.timestamps_ms.dtype == np.int64 and fast.rotations.shape == (n, 3, 3)


def reorder(s: dict) -> dict:
    return {"translation": s["translation"], "timeStamp": s["timeStamp"], "rotation": s["rotation"]}


VALID_VARIANTS = {
    "compact": lambda d: json.dumps(d, separators=(",", ":")),
    "keys reordered": lambda d: json.dumps([reorder(s) for s in d], indent=2),
    "lowercase exponents": lambda d: json.dumps(d, indent=2).replace("E-", "e-"),
    "extra key": lambda d: json.dumps([{**s, "speed": 1.5} for s in d], indent=2),
    "float timestamps": lambda d: json.dumps([{**s, "timeStamp": float(s["timeStamp"])} for s in d], indent=2),
    "crlf": lambda d: json.dumps(d, indent=2).replace("\n", "\r\n"),
    "not orthonormal": lambda d: unity(
        [{**s, "rotation": [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]} for s in d]
    ),
}


@pytest.mark.parametrize("variant", VALID_VARIANTS)
def test_other_valid_layouts_read_the_same_values(tmp_path: Path, variant: str) -> None:
    data = samples(6, seed=3)
    data[0]["translation"][0] = 4.437317e-05
    path = write(tmp_path / "t.json", VALID_VARIANTS[variant](data))
    (result,) = tj.read_trajectories([path])
    assert isinstance(result, tj.Trajectory), result
    assert same(result, tj.read_trajectory_strict(path))
    written = json.loads(path.read_text())
    assert np.array_equal(result.rotations, np.array([s["rotation"] for s in written]))
    assert np.array_equal(result.timestamps_ms, [s["timeStamp"] for s in data])


def damage(text: str, kind: str) -> str:
    data = json.loads(text)
    if kind == "quoted number":
        data[1]["translation"][2] = "0.5"
    elif kind == "boolean":
        data[1]["translation"][2] = True
    elif kind == "null":
        data[2]["rotation"][0][0] = None
    elif kind == "2x2 rotation":
        data[1]["rotation"] = [[1.0, 0.0], [0.0, 1.0]]
    elif kind == "flat rotation":
        data[1]["rotation"] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    elif kind == "missing key":
        del data[1]["translation"]
    elif kind == "time goes back":
        data[2]["timeStamp"] = data[1]["timeStamp"] - 1
    elif kind == "fractional ms":
        data[2]["timeStamp"] = data[2]["timeStamp"] + 0.5
    elif kind == "empty":
        data = []
    elif kind == "not a list":
        data = {"samples": data}
    elif kind == "sample not an object":
        data[1] = [1, 2, 3]
    return unity(data)


DAMAGE = [
    "quoted number",
    "boolean",
    "null",
    "2x2 rotation",
    "flat rotation",
    "missing key",
    "time goes back",
    "fractional ms",
    "empty",
    "not a list",
    "sample not an object",
]


@pytest.mark.parametrize("kind", DAMAGE)
def test_damaged_files_are_errors_naming_the_file(tmp_path: Path, kind: str) -> None:
    good = write(tmp_path / "good.json", unity(samples(4, seed=1)))
    bad = write(tmp_path / "bad.json", damage(unity(samples(4, seed=2)), kind))
    results = tj.read_trajectories([good, bad, good])
    assert isinstance(results[0], tj.Trajectory) and isinstance(results[2], tj.Trajectory)
    error = results[1]
    assert isinstance(error, DataError) and error.path == bad
    with pytest.raises(DataError) as strict:
        tj.read_trajectory_strict(bad)
    assert str(error) == str(strict.value)  # the same message as the strict reader
    with pytest.raises(DataError):
        tj.read_trajectory(bad)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 0.999))
def test_any_truncation_is_an_error(tmp_path: Path, cut: float) -> None:
    text = unity(samples(3, seed=5))
    path = write(tmp_path / "t.json", text[: int(len(text.rstrip()) * cut)])
    (result,) = tj.read_trajectories([path])
    assert isinstance(result, DataError) and result.path == path


def test_a_bad_file_in_a_big_batch_does_not_spoil_the_others(tmp_path: Path) -> None:
    paths = [write(tmp_path / f"{i}.json", unity(samples(3, seed=i))) for i in range(9)]
    # '0..' keeps the layout's byte counts, so only the batched parse notices it; the batch is then
    # halved until the bad file is found, and that one goes to the strict reader
    paths[4].write_text(paths[4].read_text().replace("0.", "0..", 1))
    results = tj.read_trajectories(paths)
    assert [isinstance(r, DataError) for r in results] == [i == 4 for i in range(9)]
    for path, result in zip(paths, results, strict=True):
        if isinstance(result, tj.Trajectory):
            assert same(result, tj.read_trajectory_strict(path))


def test_missing_file_is_reported_per_file(tmp_path: Path) -> None:
    good = write(tmp_path / "good.json", unity(samples(2)))
    results = tj.read_trajectories([tmp_path / "gone.json", good])
    assert isinstance(results[0], DataError) and "missing file" in str(results[0])
    assert isinstance(results[1], tj.Trajectory)


def test_strict_mode_never_uses_the_fast_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path / "t.json", unity(samples(3)))
    monkeypatch.setattr(tj, "_fast_csv", lambda raw: pytest.fail("fast path used"))
    (result,) = tj.read_trajectories([path], strict=True)
    assert isinstance(result, tj.Trajectory)


def test_trajectory_repr_and_properties(tmp_path: Path) -> None:
    path = write(tmp_path / "x_trajectory.json", unity(samples(4, t0=1000)))
    t = tj.read_trajectory(path)
    assert len(t) == 4 and t.start_ms == t.timestamps_ms[0] and t.end_ms == t.timestamps_ms[-1]
    assert t.duration_s == (t.end_ms - t.start_ms) / 1000
    assert repr(t).startswith("Trajectory(4 samples") and "x_trajectory.json" in repr(t)


@pytest.mark.parametrize("stamp", ["1e300", "99999999999999999999999", "9223372036854775807", "-1e300"])
@pytest.mark.parametrize("strict", [False, True])
def test_timestamps_beyond_range_are_reported_not_wrapped(tmp_path: Path, stamp: str, strict: bool) -> None:
    data = samples(5)
    text = unity(data)
    last = str(data[-1]["timeStamp"])
    text = text[::-1].replace(last[::-1], stamp[::-1], 1)[::-1]  # the last sample's timeStamp
    path = write(tmp_path / "t_trajectory.json", text)
    (result,) = tj.read_trajectories([path], strict=strict)
    assert isinstance(result, DataError), result
    assert "timeStamp" in str(result)


def test_only_regular_files_are_read(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "fifo_trajectory.json"
    os.mkfifo(fifo)
    zero = tmp_path / "zero_trajectory.json"
    zero.symlink_to("/dev/zero")
    loop = tmp_path / "loop_trajectory.json"
    loop.symlink_to(loop)
    for path in (fifo, zero, loop):
        with pytest.raises(DataError) as info:
            tj.read_trajectory_strict(path)
        assert path.name in str(info.value)
    for result, path in zip(tj.read_trajectories([fifo, zero, loop]), (fifo, zero, loop), strict=True):
        assert isinstance(result, DataError) and path.name in str(result)
