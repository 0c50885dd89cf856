"""``packseq data stats|export|check`` through the CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from packseq.cli.main import main
from packseq.data import layout
from tests.fixtures.factories import write_dataset, write_scene


@pytest.fixture
def root(tmp_path: Path) -> Path:
    return write_dataset(tmp_path / "boxed", participants=2, scenes_per_participant=3, seed=4)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_stats_json_has_the_issue_keys(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "data", "stats", str(root), "--json")
    assert code == 0
    result = json.loads(out)
    assert result["scenes"] == 6 and result["participants"] == 2
    assert set(result["objects_per_scene"]) == {"mean", "min", "max"}
    assert set(result["duration_s"]) == {"mean", "sd"} and set(result["gamma"]) == {"shape", "scale"}
    assert isinstance(result["seconds_per_object"], float) and result["skipped"] == []


def test_stats_table(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "data", "stats", str(root))
    assert code == 0 and "BoxED statistics" in out and "seconds per object" in out and "placements per object" in out


def test_stats_on_a_broken_dataset_fails_in_one_line_or_skips(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_scene(root, 7, 1, broken="wrong_type")
    code, out, err = run(capsys, "data", "stats", str(root), "--json")
    assert code == 1 and out == "" and err.count("\n") == 1 and "placeTranslation" in err and "p7_s1" in err
    code, out, _ = run(capsys, "data", "stats", str(root), "--json", "--skip-invalid")
    assert code == 0
    assert [s["scene"] for s in json.loads(out)["skipped"]] == ["p7_s1"]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_export_by_extension(root: Path, tmp_path: Path, suffix: str, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / f"out{suffix}"
    code, out, _ = run(capsys, "data", "export", str(root), "-o", str(target), "--json")
    assert code == 0 and json.loads(out)["rows"] > 0
    frame = pd.read_csv(target) if suffix == ".csv" else pd.read_parquet(target)
    columns = "participant scene step object unique_id replaced place_x place_y place_z traj_start_ms traj_end_ms"
    assert set(columns.split()) | {"traj_samples"} <= set(frame.columns)
    assert len(frame) == json.loads(out)["rows"]


def test_export_rejects_an_unknown_extension(root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "data", "export", str(root), "-o", str(tmp_path / "out.xlsx"))
    assert code == 1 and "'.xlsx'" in err and ".csv" in err and ".parquet" in err
    assert not (tmp_path / "out.xlsx").exists()


def test_check_lists_skipped_and_anomalies(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_scene(root, 7, 1, broken="truncated_trajectory")
    (root / "notes").mkdir()
    code, out, _ = run(capsys, "data", "check", str(root), "--json")
    assert code == 1  # skipped entries would be missing from every analysis
    result = json.loads(out)
    assert {s["scene"] for s in result["skipped"]} == {"p7_s1", "notes"}
    assert result["scenes"] == 6
    code, out, _ = run(capsys, "data", "check", str(root))
    assert code == 1 and "6 scenes load; 2 skipped" in out and "p7_s1" in out


def test_check_exit_code_is_0_with_anomalies_only(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = root / "p1_s1"
    events = json.loads((folder / layout.PICKPLACE).read_text())
    events[0]["placeTranslation"] = [0.2, 1.3, -0.1]
    (folder / layout.PICKPLACE).write_text(json.dumps(events))
    for flags in ([], ["--json"]):
        code, out, _ = run(capsys, "data", "check", str(root), *flags)
        assert code == 0 and "place_out_of_range" in out


def test_missing_root_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "data", "stats", str(tmp_path / "nope"))
    assert (
        code == 1
        and err == f"error: {tmp_path / 'nope'}: does not exist (expected a BoxED root with p<P>_s<S> scene folders)\n"
    )


@pytest.mark.parametrize("command", ["stats", "check", "export"])
def test_nothing_on_stderr_when_it_is_not_a_terminal(
    root: Path, tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    extra = ["-o", str(tmp_path / "out.csv")] if command == "export" else []
    for flags in ([], ["--json"]):
        code, _, err = run(capsys, "data", command, str(root), *extra, *flags)
        assert code == 0 and err == ""  # a transient progress bar used to leave an empty line
