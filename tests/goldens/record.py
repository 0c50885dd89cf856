"""Record (or check) the golden outputs that pin packseq's behaviour across refactors (issue 11).

Goldens are digests and aggregate numbers, never BoxED's own files: a per-scene plan is kept as a sha256 of
its JSON line, keyed by scene and method. Run from the repository root:

    PACKSEQ_BOXED=/path/to/BoxED/Dataset python tests/goldens/record.py      # rewrite tests/goldens/*.json

The test ``tests/test_goldens.py`` computes the same outputs and compares them with the recorded ones.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

from typer.testing import CliRunner

HERE = Path(__file__).parent
PLAN_METHODS = (
    "attributes",
    "beam",
    "beam-3",
    "beam-n",
    "greedy",
    "random",
    "sample",
    "position",
    "precedence",
    "plackett-luce",
    "vmm",
)
EVAL_METHODS = "random,position,greedy,beam-n,beam-3,attributes"
STATS_CASES = (("15/17", "8/16"), ("3/20", "12/20"))


def _cli(args: list[str], stdin: str | None = None) -> str:
    from packseq.cli.main import app

    result = CliRunner().invoke(app, args, input=stdin)
    if result.exit_code != 0:
        raise RuntimeError(f"packseq {' '.join(args)} exited {result.exit_code}: {result.output}")
    return result.stdout


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def plan_requests(root: Path) -> list[tuple[str, dict[str, Any]]]:
    from packseq.data import Dataset

    requests = []
    for scene in Dataset.open(root):
        objects = sorted(scene.order)
        for method in PLAN_METHODS:
            request: dict[str, Any] = {"objects": objects, "method": method}
            if method in ("random", "sample"):
                request["seed"] = 7
            requests.append((f"{scene.name}|{method}", request))
    return requests


def plans(root: Path, verb: str) -> dict[str, str]:
    """sha256 of every ``plan``/``predict --batch`` answer, keyed ``scene|method``."""
    requests = plan_requests(root)
    stdin = "\n".join(json.dumps(r) for _, r in requests) + "\n"
    lines = [json.loads(line) for line in _cli([verb, "--batch", "-"], stdin).splitlines() if line.strip()]
    assert len(lines) == len(requests), (len(lines), len(requests))
    out = {}
    for (key, _), answer in zip(requests, lines, strict=True):
        answer.pop("line", None)
        out[key] = _digest(json.dumps(answer, sort_keys=True))
    return out


def evaluation(root: Path) -> dict[str, Any]:
    doc = json.loads(
        _cli(
            ["evaluate", str(root), "--folds", "3", "--seed", "0", "--methods", EVAL_METHODS, "--json", "--no-progress"]
        )
    )
    return doc


def stats() -> dict[str, Any]:
    return {f"{a} {b}": json.loads(_cli(["stats", "compare", a, b, "--json"])) for a, b in STATS_CASES}


def trained(root: Path, tmp: Path) -> dict[str, Any]:
    """The trained model file: an exact digest of what counting decides (chain, names, vocabulary, options,
    provenance), and under ``fitted`` what optimisation fits (families, temperatures). Those move in the sixth
    digit with the numpy/scipy release, so they are compared within a tolerance against the shipped default
    model, which ``packseq train`` made from the same data, instead of by digest."""
    out = tmp / "golden-model.json"
    _cli(["train", str(root), "-o", str(out), "--json"])
    doc = json.loads(out.read_text())
    doc["provenance"].pop("created", None)
    doc["provenance"].pop("packseq_version", None)
    doc.pop("packseq_version", None)
    fitted = {"families": doc.pop("families", {}), "temperatures": doc.pop("temperatures", {})}
    return {
        "content_hash": doc["provenance"]["content_hash"],
        "digest": _digest(json.dumps(doc, sort_keys=True)),
        "fitted": fitted,
    }


def record_all(root: Path, tmp: Path) -> dict[str, Any]:
    return {
        "plan": plans(root, "plan"),
        "predict": plans(root, "predict"),
        "evaluate": evaluation(root),
        "stats": stats(),
        "train": {k: v for k, v in trained(root, tmp).items() if k != "fitted"},
    }


if __name__ == "__main__":
    import tempfile

    root = Path(os.environ.get("PACKSEQ_BOXED") or sys.exit("set PACKSEQ_BOXED"))
    with tempfile.TemporaryDirectory() as tmp:
        goldens = record_all(root, Path(tmp))
    for name, value in goldens.items():
        (HERE / f"{name}.json").write_text(json.dumps(value, indent=1, sort_keys=True) + "\n")
        print(name, len(value))
