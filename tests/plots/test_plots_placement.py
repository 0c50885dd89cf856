"""``packseq plot placement`` and ``plot placement-errors``: a wrong JSON file is named in one line with what was
expected, the slow parts show progress on a terminal, and the error chart's legend covers no bar."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from rich.console import Console

from packseq.cli import _output
from packseq.cli.main import main
from packseq.data import Dataset
from packseq.plots import PlacementErrorsDisplay
from tests.fixtures.factories import write_dataset

EVALUATION = "packseq evaluate DATASET --placements --json"


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("boxed"), participants=3, scenes_per_participant=2, seed=4)


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("doc", "says"),
    [
        ({"per_object": {"learned": {"013 apple": 5}}}, "per_object.learned.013 apple is a number"),
        ({"per_object": {"learned": 5}}, "per_object.learned is a number"),
        ({"per_object": {"learned": {"013 apple": {"n": 3}}}}, "per_object.learned.013 apple has no error_cm_median"),
        ({"per_object": {"learned": {"013 apple": {"error_cm_median": "8"}}}}, "error_cm_median is a string"),
        ({"per_object": []}, "per_object is a list"),
        ({"per_object": {}}, "per_object is empty"),
        ({}, "no per_object;"),
        ([1, 2], "got a list"),
        ({"scenes": 3, "placements": 40, "objects": {}, "out_of_frame": {}}, "looks like `packseq data placements"),
    ],
)
def test_wrong_json_is_one_line_naming_the_file_and_what_was_expected(
    doc: object, says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "wrong.json"
    source.write_text(json.dumps(doc))
    code, _, err = run(capsys, "plot", "placement-errors", str(source), "-o", str(tmp_path / "e.png"))
    assert code != 0
    line = err.strip()
    assert len(line.splitlines()) == 1 and line.startswith(f"error: {source}: ")
    assert says in line and "internal error" not in line and "older packseq" not in line
    assert EVALUATION in line or "not a number" in line
    assert not (tmp_path / "e.png").exists()


def test_data_placements_json_is_refused_by_name(synthetic: Path, tmp_path: Path, capsys) -> None:
    """The output of another command (it has an integer ``placements`` key) names the command it came from."""
    code, out, _ = run(capsys, "data", "placements", str(synthetic), "--json")
    assert code == 0
    source = tmp_path / "dp.json"
    source.write_text(out)
    code, _, err = run(capsys, "plot", "placement-errors", str(source), "-o", str(tmp_path / "e.png"))
    assert code != 0 and "looks like `packseq data placements --json`" in err and str(source) in err


def test_evaluation_json_plots(synthetic: Path, tmp_path: Path, capsys) -> None:
    code, out, _ = run(capsys, "evaluate", str(synthetic), "--placements", "--folds", "3", "--json")
    assert code == 0
    source = tmp_path / "eval.json"
    source.write_text(out)
    code, out, _ = run(capsys, "plot", "placement-errors", str(source), "-o", str(tmp_path / "e.png"), "--json")
    assert code == 0
    expected = {
        m: {o: v["error_cm_median"] for o, v in per.items()}
        for m, per in json.loads(source.read_text())["per_object"].items()
    }
    assert json.loads(out)["median_error_cm"] == expected


def test_legend_covers_no_bar() -> None:
    """Six methods with bars reaching the right edge on every row: the legend sits outside every bar."""
    objects = [f"0{n:02d} thing" for n in range(24)]
    methods = ["centre", "type-mean", "lowest-spot", "learned", "learned-mean", "learned-mode"]
    errors = {m: {o: 10.0 + 0.1 * k for o in objects} for k, m in enumerate(methods)}
    display = PlacementErrorsDisplay(errors, objects).plot()
    figure = display.figure_
    renderer = figure.canvas.get_renderer() if hasattr(figure.canvas, "get_renderer") else figure._get_renderer()
    figure.draw(renderer)
    legends = [*figure.legends, *(ax.get_legend() for ax in figure.axes if ax.get_legend() is not None)]
    assert len(legends) == 1
    box = legends[0].get_window_extent(renderer)
    bars = [p.get_window_extent(renderer) for ax in figure.axes for p in ax.patches]
    assert len(bars) == len(objects) * len(methods)
    assert not [b for b in bars if b.overlaps(box)]


class _Terminal:
    """A stderr console that says it is a terminal, so the transient progress output can be read back."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.file = io.StringIO()
        monkeypatch.setattr(_output, "err_console", Console(file=self.file, force_terminal=True, width=120))

    def text(self) -> str:
        return self.file.getvalue()


def test_placement_errors_shows_fold_progress(synthetic: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    calls: list[int] = []
    display = PlacementErrorsDisplay.from_dataset(Dataset.open(synthetic), folds=3, progress=calls.append)
    assert calls == [1, 1, 1] and display.errors_cm
    terminal = _Terminal(monkeypatch)
    code, _, _ = run(capsys, "plot", "placement-errors", str(synthetic), "--folds", "3", "-o", str(tmp_path / "e.png"))
    assert code == 0 and "evaluating placements" in terminal.text() and "3/3" in terminal.text()
    quiet = _Terminal(monkeypatch)  # --json keeps stderr quiet, as every plot command
    assert (
        main(["plot", "placement-errors", str(synthetic), "--folds", "3", "-o", str(tmp_path / "q.png"), "--json"]) == 0
    )
    assert "evaluating placements" not in quiet.text()


def test_placement_says_it_is_fitting(synthetic: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    terminal = _Terminal(monkeypatch)
    scene = next(iter(Dataset.open(synthetic))).name
    code, _, _ = run(capsys, "plot", "placement", str(synthetic), scene, "-o", str(tmp_path / "p.png"))
    assert code == 0
    assert "fitting the placement model on the 4 scenes of other participants" in terminal.text()
