"""packseq train --engine spark on a real local Spark: the same model file as the in-memory path."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.engines.synthetic import write_log
from packseq.errors import InputError
from tests.fixtures.engine_support import engine_model, log_frame, memory_model

pytest.importorskip("pyspark")
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def spark():
    """One local Spark for the module (the engine reuses the active session)."""
    from packseq.engines.spark import session

    spark = session("local[2]")
    yield spark
    spark.stop()


@pytest.mark.realdata
def test_boxed_log_gives_the_in_memory_model_file(spark, boxed_root: Path, tmp_path: Path) -> None:
    orders = [tuple(o) for o in Dataset.open(boxed_root).orders()]
    path = tmp_path / "orders.parquet"
    log_frame(orders).sample(frac=1.0, random_state=7).to_parquet(path)  # rows out of order
    expected = memory_model(path)
    assert engine_model(path, "spark") == expected
    assert expected["families"] and expected["chain"]["transitions"]


def test_synthetic_folder_matches_the_duckdb_and_in_memory_models(spark, tmp_path: Path) -> None:
    folder = tmp_path / "log"
    write_log(folder, 3000, 200, seed=11, chunk=700, files=2)
    single = tmp_path / "log.parquet"
    pd.concat([pd.read_parquet(f) for f in sorted(folder.glob("*.parquet"))], ignore_index=True).to_parquet(single)
    options = {"min_support": 0.005, "families": []}
    got = engine_model(folder, "spark", **options)
    assert got == engine_model(folder, "duckdb", **options)
    expected = memory_model(single, **options)
    expected["provenance"]["source"] = "log"
    assert got == expected and len(got["chain"]["transitions"]) > 50


def test_bad_logs_fail_in_one_line(spark, tmp_path: Path) -> None:
    from packseq.engines.spark import count_logs

    good = log_frame([["a", "b", "c"], ["b", "c"]])
    cases = [
        (good.drop(columns="object"), r"missing column\(s\) object"),
        (good.assign(position=[0, 1, 1, 0, 1]), r"bad.parquet: row 3: sequence 'order-0' has position 1 twice"),
        (good.assign(object=["a", None, "c", "b", "c"]), r"bad.parquet: row 2: column 'object' must be a non-empty"),
    ]
    for frame, message in cases:
        path = tmp_path / "bad.parquet"
        frame.to_parquet(path)
        with pytest.raises(InputError, match=message) as info:
            count_logs(path)
        assert "\n" not in str(info.value)


def test_an_unreachable_master_is_one_line_naming_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from tests.fixtures.server_support import free_port

    path = tmp_path / "log.parquet"
    log_frame([["a", "b"]]).to_parquet(path)
    master = f"spark://127.0.0.1:{free_port()}"
    code = main(["train", str(path), "--engine", "spark", "--master", master, "-o", str(tmp_path / "m.json")])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and f"--master {master}: no Spark master answers" in err
    code = main(["train", str(path), "--engine", "spark", "--master", "mesos://x", "-o", str(tmp_path / "m.json")])
    assert code == 1 and "expected local[N], spark://HOST:PORT" in capsys.readouterr().err


def test_cli_trains_with_spark(spark, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "log.parquet"
    log_frame([["a", "b", "c"], ["a", "c", "b"]] * 5).to_parquet(path)
    out = tmp_path / "m.json"
    code = main(["train", str(path), "--engine", "spark", "-o", str(out), "--families", "none", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["engine"] == "spark" and result["sequences"] == 10
    assert json.loads(out.read_text())["chain"]["states"] == ["<start>", "a", "b", "c"]
