"""packseq train --family-option KIND.OPTION=VALUE."""

from __future__ import annotations

import json

import pytest

from packseq.catalogue import CATALOGUE
from packseq.cli.main import main
from packseq.cli.train import parse_family_options

K = list(CATALOGUE.keys)
ORDERS = [K[:4], [K[0], K[2], K[1], K[3]], [K[1], K[0], K[3]], K[2:6]] * 6


@pytest.fixture
def source(tmp_path):
    path = tmp_path / "orders.jsonl"
    path.write_text("".join(json.dumps(o) + "\n" for o in ORDERS))
    return path


def test_family_options_reach_the_model_file(tmp_path, source, capsys):
    out = tmp_path / "m.json"
    argv = ["train", str(source), "-o", str(out), "--families", "plackett-luce,vmm", "--json"]
    argv += ["--family-option", "plackett-luce.l2=3.5", "--family-option", "vmm.depth=1"]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    assert doc["options"]["family_options"] == {"plackett-luce": {"l2": 3.5}, "vmm": {"depth": 1}}
    assert doc["families"]["plackett-luce"]["options"]["l2"] == 3.5
    assert len(doc["families"]["vmm"]["multipliers"]) == 1


def test_values_are_json_scalars_else_text():
    parsed = parse_family_options(["a.x=3", "a.y=2.5", "a.z=true", "a.w=null", "b.p=some/file.json", "b.q=[1]"])
    assert parsed == {"a": {"x": 3, "y": 2.5, "z": True, "w": None}, "b": {"p": "some/file.json", "q": "[1]"}}


@pytest.mark.parametrize(
    ("option", "message"),
    [
        ("l2=3", "expected KIND.OPTION=VALUE"),
        ("plackett-luce.l2", "expected KIND.OPTION=VALUE"),
        (".l2=3", "expected KIND.OPTION=VALUE"),
        ("plackett-luce.l2_transtion=3", "unknown option 'l2_transtion'"),
        ("nosuch.l2=3", "unknown model family 'nosuch'"),
        ("vmm.depth=1.5", "option 'depth' must be an integer"),
    ],
)
def test_bad_family_options_are_one_line_errors(tmp_path, source, capsys, option, message):
    argv = ["train", str(source), "-o", str(tmp_path / "m.json"), "--family-option", option]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.json").exists()
