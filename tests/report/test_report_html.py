"""``packseq report``: one self-contained HTML page with the statistics, every figure and the chain."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import sys
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.markov.chain import MarkovChain
from packseq.plots import ChainDisplay, DurationsDisplay
from packseq.report import build_report
from packseq.report.html import _embed, _evaluation_html
from packseq.training import train_model
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_png_not_blank, durations_from_files

FIGURES = ["durations", "placements", "placements-all", "orientations", "sweep", "chain"]


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("boxed"), participants=3, scenes_per_participant=3, seed=8)


@pytest.fixture(scope="module")
def cli_report(synthetic: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict, str]:
    """One CLI run (the expensive part) shared by the tests below: exit code, --json output, the page."""
    out = tmp_path_factory.mktemp("report") / "r.html"
    stdout = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
    argv = ["report", str(synthetic), "-o", str(out), "--json", "--evaluate", "--folds", "3", "--dpi", "30"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "stdout", stdout)
        code = main([*argv, "--methods", "position,random"])
        stdout.flush()
    return code, json.loads(stdout.buffer.getvalue()), out.read_text(encoding="utf-8")


def _assert_self_contained(page: str) -> None:
    assert page.startswith("<!DOCTYPE html>")
    assert "<script" not in page and "<link" not in page
    assert not re.search(r"""(src|href)\s*=\s*["'](https?:|//)""", page), "the page fetches something"
    assert not re.search(r"url\((?!#)", page), "the page refers to an outside resource"


def test_report_cli_page(cli_report: tuple[int, dict, str], synthetic: Path) -> None:
    code, doc, page = cli_report
    assert code == 0
    _assert_self_contained(page)
    assert doc["figures"] == FIGURES
    assert doc["dataset"]["scenes"] == len(Dataset.open(synthetic))
    durations, _ = durations_from_files(synthetic)
    assert doc["dataset"]["duration_s"]["mean"] == pytest.approx(durations.mean(), abs=1e-4)
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', page)
    assert len(images) == 5  # the chain is inline SVG (or Graphviz source where dot is missing)
    for data in images:
        assert_png_not_blank(base64.b64decode(data))
    assert "digraph packseq_chain" in page
    if shutil.which("dot"):
        assert page.count("<svg") == 1
    assert 'id="evaluation"' in page and ">position<" in page and ">random<" in page
    assert f"{doc['dataset']['placements']}" in page


def test_report_json_is_a_compact_summary(cli_report: tuple[int, dict, str], synthetic: Path) -> None:
    """--json gives the output, its size, the dataset statistics, the chain's size and the evaluation's numbers."""
    _, doc, page = cli_report
    assert set(doc) == {"output", "bytes", "figures", "dataset", "chain", "evaluation", "placements", "turing", "sim"}
    assert doc["placements"] is None and doc["turing"] is None and doc["sim"] is None  # not asked for
    assert not re.search(r'id="(placements-evaluation|turing|simulation)"', page)
    assert doc["bytes"] == len(page.encode("utf-8")) == Path(doc["output"]).stat().st_size
    chain = ChainDisplay.from_chain(MarkovChain.fit(Dataset.open(synthetic).orders(), min_support=0.032))
    assert doc["chain"] == {
        "states": len(chain.states),
        "transitions": len(chain.edges),
        "layers": len(chain.layers),
        "unreachable": len(chain.unreachable),
        "back_edges": len(chain.back_edges),
    }
    evaluation = doc["evaluation"]
    assert evaluation["folds"] == 3 and evaluation["scenes"] == doc["dataset"]["scenes"]
    assert set(evaluation["methods"]) == {"position", "random"}
    for figures in evaluation["methods"].values():
        tau = figures["kendall_tau"]
        assert -1 <= tau["mean"] <= 1 and tau["ci95"][0] <= tau["mean"] <= tau["ci95"][1]
        assert f"{tau['mean']:.3f} [{tau['ci95'][0]:.3f}, {tau['ci95'][1]:.3f}]" in page  # the numbers shown
    assert len(json.dumps(doc)) < 4000  # no edge lists, no per-scene data


def test_report_rejects_other_extensions(synthetic: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(synthetic), "-o", str(tmp_path / "r.pdf")]) == 1
    assert "expected a .html output" in capsys.readouterr().err


def test_inline_svgs_do_not_share_ids() -> None:
    pages = [
        _embed(DurationsDisplay.from_durations([50.0, 70.0, 90.0], [5, 6, 8]), "svg", "d", 30, prefix)
        for prefix in ("a", "b")
    ]
    page = "".join(pages)
    assert "<?xml" not in page and "DOCTYPE" not in page and page.count("<svg") == 2
    ids = re.findall(r'\bid="([^"]+)"', page)
    assert ids and len(ids) == len(set(ids))
    referenced = set(re.findall(r"url\(#([^)]+)\)", page)) | set(re.findall(r'href="#([^"]+)"', page))
    assert referenced <= set(ids)


def test_evaluation_table_cells() -> None:
    html = _evaluation_html(
        {
            "methods": {"beam-3": {"kendall_tau": {"mean": 0.5, "ci95": [0.4, 0.6]}, "nll": None}},
            "folds": 3,
            "scenes": 9,
        }
    )
    assert "0.500 [0.400, 0.600]" in html and "Kendall τ-b" in html and "n/a" in html and "9 test scenes" in html


def test_evaluation_table_is_the_evaluations_one_definition() -> None:
    """The HTML table's columns are packseq.evaluation.table's, in its order, as in the markdown report."""
    from packseq.evaluation.table import METRIC_LABELS, METRICS
    from packseq.report import evaluation as md

    assert md.COLUMNS is METRIC_LABELS
    figures = {m: {"mean": 0.5, "ci95": [0.4, 0.6]} for m in reversed(METRICS)}  # given in another order
    html = _evaluation_html({"methods": {"beam-3": figures}, "folds": 3, "scenes": 9})
    headers = re.findall(r"<th>([^<]*)</th>", html)
    assert headers == ["method", *(METRIC_LABELS[m] for m in METRICS)]


def test_build_report_trains_nothing(synthetic: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a model the page has no chain section: the caller (packseq report) trains one if it wants it."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("build_report trained a chain")

    ds = Dataset.open(synthetic).load_trajectories()
    with monkeypatch.context() as mp:
        mp.setattr(MarkovChain, "fit", refuse)
        page, summary = build_report(ds, dpi=20)
    assert summary["figures"] == [f for f in FIGURES if f != "chain"]
    assert summary["chain"] is None and "digraph" not in page
    model = train_model(ds.orders(), min_support=0.2, families=())
    page, summary = build_report(ds, model=model, model_source="a test model", dpi=20)
    assert summary["figures"] == FIGURES and "From a test model:" in page
    assert "support threshold 0.2" in page  # the chain's title names the model's threshold


@pytest.mark.realdata
def test_report_real(boxed_root: Path) -> None:
    ds = Dataset.open(boxed_root).load_trajectories()
    page, summary = build_report(ds, model=train_model([o for o in ds.orders() if o], families=()), dpi=30)
    _assert_self_contained(page)
    assert summary["figures"] == FIGURES
    assert summary["dataset"]["scenes"] == len(ds) and summary["chain"]["unreachable"] == 0
    assert summary["chain"]["states"] == 25 and summary["chain"]["layers"] >= 2  # <start> and BoxED's 24 objects
    assert summary["evaluation"] is None  # not asked for
    assert ">Strawberry<" in page  # the per-object table


def test_report_polish(cli_report: tuple[int, dict, str], synthetic: Path) -> None:
    """No -0.000; every caption names its command; docs are links; the chain fits the page width."""
    _, _, page = cli_report
    assert "-0.000" not in page and "+0.000" not in page
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page, flags=re.S)
    assert len(captions) == 6 and all("Command: <code>packseq plot " in c for c in captions)
    assert f"packseq plot chain {synthetic} --min-support 0.032 -o chain.svg" in page
    assert f"Command: <code>packseq evaluate {synthetic} --folds 3 --methods position,random</code>" in page
    assert '<a href="docs/figures.md">' in page and '<a href="docs/evaluation.md">' in page
    if shutil.which("dot"):
        (chain_svg,) = re.findall(r"<svg[^>]*>", page)
        assert 'width="100%"' in chain_svg and "viewBox" in chain_svg and "pt" not in chain_svg.split("viewBox")[0]


def test_signed_numbers_never_show_a_negative_zero() -> None:
    from packseq.evaluation.table import format_cell
    from packseq.report.html import _signed

    assert [_signed(v) for v in (-0.0001, 0.0, 0.0004, -0.1234, 0.1236)] == [
        "0.000", "0.000", "0.000", "-0.123", "+0.124",
    ]  # fmt: skip
    assert format_cell(-0.0002, -0.0004, 0.1) == "0.000 [0.000, 0.100]"


def test_best_value_per_column_is_marked() -> None:
    figures = {
        "a": {"kendall_tau": {"mean": 0.6, "ci95": [0.5, 0.7]}, "nll": {"mean": 1.2, "ci95": [1.1, 1.3]}},
        "b": {"kendall_tau": {"mean": 0.4, "ci95": [0.3, 0.5]}, "nll": {"mean": 0.9, "ci95": [0.8, 1.0]}},
        "c": {"kendall_tau": {"mean": 0.6, "ci95": [0.5, 0.7]}, "nll": None},
    }
    html = _evaluation_html({"methods": figures, "folds": 3, "scenes": 9})
    rows = re.findall(r"<tr>(.*?)</tr>", html)[1:]
    marked = [re.findall(r"<td class=best>([^<]*)</td>", row) for row in rows]
    assert marked == [["0.600 [0.500, 0.700]"], ["0.900 [0.800, 1.000]"], ["0.600 [0.500, 0.700]"]]  # NLL: lowest


def test_build_report_reports_progress(synthetic: Path) -> None:
    steps: list[str] = []
    ds = Dataset.open(synthetic)
    model = train_model(ds.orders(), families=())
    build_report(ds, model=model, dpi=20, progress=steps.append)
    assert steps == [*FIGURES[:1], "placements", "placements-all", "orientations", "sweep", "chain"]
