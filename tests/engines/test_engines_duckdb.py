"""packseq train --engine duckdb: the same model file as the in-memory path, from Parquet logs."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.engines.synthetic import write_log
from packseq.errors import InputError
from tests.fixtures.engine_support import engine_model, log_frame, memory_model

pytest.importorskip("duckdb")


@pytest.fixture(scope="module")
def boxed_log(tmp_path_factory, boxed_root) -> Path:
    """The shared data's packing orders as a Parquet log."""
    orders = [tuple(o) for o in Dataset.open(boxed_root).orders()]
    path = tmp_path_factory.mktemp("boxed") / "orders.parquet"
    log_frame(orders).to_parquet(path)
    return path


@pytest.mark.realdata
def test_boxed_log_gives_the_in_memory_model_file_families_included(boxed_log: Path) -> None:
    expected = memory_model(boxed_log)
    got = engine_model(boxed_log, "duckdb")
    assert got == expected
    assert got["families"] and got["chain"]["transitions"]
    assert "families_sample" not in got["provenance"]


@pytest.mark.realdata
@pytest.mark.parametrize("min_support", [0.0, 0.01, 0.1])
def test_boxed_log_rows_shuffled_gives_the_same_model(boxed_log: Path, tmp_path: Path, min_support: float) -> None:
    shuffled = tmp_path / "shuffled.parquet"
    pd.read_parquet(boxed_log).sample(frac=1.0, random_state=3).to_parquet(shuffled)
    options = {"min_support": min_support, "families": []}
    assert engine_model(shuffled, "duckdb", **options) == memory_model(shuffled, **options)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory) -> Path:
    """A synthetic log over 300 objects, split over three files in a folder."""
    folder = tmp_path_factory.mktemp("synthetic") / "log"
    write_log(folder, 6000, 300, seed=5, chunk=1000, files=3)
    return folder


def _concatenated(folder: Path, target: Path) -> Path:
    frames = [pd.read_parquet(f) for f in sorted(folder.glob("*.parquet"))]
    pd.concat(frames, ignore_index=True).to_parquet(target)
    return target


@pytest.mark.parametrize(("min_support", "self_loops"), [(0.0, True), (0.005, True), (0.02, False)])
def test_synthetic_folder_gives_the_model_of_its_files_concatenated(
    synthetic: Path, tmp_path: Path, min_support: float, self_loops: bool
) -> None:
    single = _concatenated(synthetic, tmp_path / "log.parquet")
    options = {"min_support": min_support, "self_loops": self_loops, "families": []}
    expected = memory_model(single, **options)
    got = engine_model(synthetic, "duckdb", memory_limit="256MB", **options)
    expected["provenance"]["source"] = got["provenance"]["source"] = "log"
    assert got == expected
    assert len(got["chain"]["transitions"]) > 50


def test_a_glob_reads_the_files_it_matches(synthetic: Path) -> None:
    whole = engine_model(synthetic, "duckdb", families=[])
    part = engine_model(str(synthetic / "part-000[01].parquet"), "duckdb", families=[])
    assert part["provenance"]["sequences"] == 4000 and whole["provenance"]["sequences"] == 6000
    assert part["provenance"]["content_hash"] != whole["provenance"]["content_hash"]


def test_families_fit_on_a_bounded_sample_named_in_a_warning(tmp_path: Path) -> None:
    from packseq.engines.train import train_from_logs
    from packseq.training import train_model
    from tests.fixtures.engine_support import model_doc

    orders = [["a", "b", "c", "d"], ["b", "a", "c", "d"], ["a", "c", "b", "d"]] * 10
    path = tmp_path / "log.parquet"
    log_frame(orders).to_parquet(path)
    with pytest.warns(UserWarning, match=r"first 12 of 30 sequences .*--family-sample"):
        model = train_from_logs(path, family_sample=12, families=["position"], min_support=0.0)
    assert model.provenance["families_sample"] == 12
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = train_model(orders[:12], families=["position"], min_support=0.0)
    assert model_doc(model)["families"] == model_doc(first)["families"]
    with pytest.warns(UserWarning, match="--family-sample is 0"):
        none = train_from_logs(path, family_sample=0, min_support=0.0)
    assert none.families == {}


# --- bad input ---------------------------------------------------------------------------------------


def _write(tmp_path: Path, frame: pd.DataFrame, name: str = "bad.parquet") -> Path:
    path = tmp_path / name
    frame.to_parquet(path)
    return path


GOOD = log_frame([["a", "b", "c"], ["b", "c"]])


@pytest.mark.parametrize(
    ("frame", "message"),
    [
        (GOOD.drop(columns="position"), r"bad.parquet: missing column\(s\) position"),
        (GOOD.assign(object=[None, "b", "c", "b", "c"]), r"bad.parquet: row 1: column 'object' must be a non-empty"),
        (GOOD.assign(object=["a", "", "c", "b", "c"]), r"bad.parquet: row 2: column 'object' must be a non-empty"),
        (GOOD.assign(object=[1, 2, 3, 2, 3]), r"column 'object' has type BIGINT; expected object names"),
        (GOOD.assign(position=["x", "1", "2", "0", "1"]), r"column 'position' has type VARCHAR; expected"),
        (GOOD.assign(position=[0.0, np.nan, 2, 0, 1]), r"bad.parquet: row 2: column 'position' must be a number"),
        (GOOD.assign(position=[0, 1, 1, 0, 1]), r"bad.parquet: row 3: sequence 'order-0' has position 1 twice"),
        (GOOD.assign(sequence_id=["s", None, "s", "t", "t"]), r"bad.parquet: row 2: column 'sequence_id' is empty"),
    ],
)
def test_bad_logs_fail_in_one_line_naming_file_row_and_column(tmp_path: Path, frame: pd.DataFrame, message: str):
    from packseq.engines.duckdb import count_logs

    with pytest.raises(InputError, match=message) as info:
        count_logs(_write(tmp_path, frame))
    assert "\n" not in str(info.value)


def test_a_missing_column_in_one_file_of_a_folder_names_that_file(tmp_path: Path) -> None:
    from packseq.engines.duckdb import count_logs

    _write(tmp_path, GOOD, "a.parquet")
    _write(tmp_path, GOOD.drop(columns="object"), "b.parquet")
    with pytest.raises(InputError, match=r"b.parquet: missing column\(s\) object"):
        count_logs(tmp_path)


def test_cli_defaults_to_duckdb_for_a_folder_and_rejects_bad_options(
    synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "model.json"
    code = main(["train", str(synthetic), "-o", str(out), "--families", "none", "--memory-limit", "1GB", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["engine"] == "duckdb" and result["sequences"] == 6000
    assert json.loads(out.read_text())["provenance"]["sequences"] == 6000
    for argv, message in [
        (["--engine", "gpu"], "--engine 'gpu': expected one of memory, duckdb, spark"),
        (["--memory-limit", "lots; DROP"], "--memory-limit 'lots; DROP'"),
        (["--master", "local[2]"], "--master applies to --engine spark"),
    ]:
        code = main(["train", str(synthetic), "-o", str(out), *argv])
        err = capsys.readouterr().err
        assert code == 1 and message in err and err.count("\n") == 1, err
    code = main(["train", str(tmp_path / "none-*.parquet"), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "no files match the glob" in err


def test_sweep_with_duckdb_matches_the_in_memory_sweep(synthetic: Path, tmp_path: Path, capsys) -> None:
    single = _concatenated(synthetic, tmp_path / "log.parquet")
    rows = []
    for argv in (["--engine", "duckdb"], []):
        assert main(["train", str(single), *argv, "--sweep", "0.001:0.02:0.005", "--json"]) == 0
        rows.append(json.loads(capsys.readouterr().out)["sweep"])
    assert rows[0] == rows[1] and len(rows[0]) == 4


def test_past_the_object_limit_only_the_families_that_scale_are_trained(tmp_path: Path) -> None:
    from packseq import models
    from packseq.engines.synthetic import object_names
    from packseq.errors import ModelError
    from packseq.training import train_model

    names = object_names(60)
    orders = [names[i : i + 5] for i in range(0, 56)]
    unbounded = {k for k in models.available() if not models.get(k).scales}
    assert unbounded and "position" not in unbounded
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = train_model(orders, min_support=0.0, family_max_objects=50)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and "60 objects is more than the families' limit of 50" in messages[0]
    assert "--family-max-objects" in messages[0] and messages[0].endswith("; trained: position")
    assert set(model.families) == {"position"}
    assert set(model.provenance["families_skipped"]) == unbounded
    assert model.families["position"].to_dict() == train_model(orders, families=["position"]).families[
        "position"
    ].to_dict()  # the same fit as without a limit (60 objects: the full candidate mask)
    assert len(model.chain.states) == 61  # the chain has no limit
    with pytest.raises(ModelError, match="cannot train families plackett-luce: 60 objects"):
        train_model(orders, families=["plackett-luce"], family_max_objects=50)
    assert set(train_model(orders, families=["position"], family_max_objects=50).families) == {"position"}
    path = tmp_path / "log.parquet"
    log_frame(orders).to_parquet(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from packseq.engines.train import train_from_logs

        logged = train_from_logs(path, min_support=0.0, family_max_objects=50, family_sample=10)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2 and "first 10 of 56 sequences" in messages[0] and "limit of 50" in messages[1]
    assert set(logged.families) == {"position"} and logged.provenance["families_sample"] == 10
