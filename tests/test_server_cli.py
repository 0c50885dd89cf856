"""``packseq serve``: argument checks before anything binds, and the warning for exposed token-less serving."""

from __future__ import annotations

import pytest

from packseq.cli.main import main
from packseq.cli.serve import _announce
from packseq.server import Settings


def test_help_lists_the_options(capsys) -> None:
    assert main(["serve", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--model", "--host", "--port", "--workers", "--token", "--study", "--max-objects", "PACKSEQ_TOKEN"):
        assert option in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--model", "/nonexistent/model.json"], "no such model file"),
        (["--workers", "0"], "workers must be at least 1"),
        (["--port", "70000"], "port must be between 1 and 65535"),
        (["--max-objects", "0"], "max_objects must be at least 1"),
        (["--study", "/nonexistent/study.sqlite"], "no such study database"),
    ],
)
def test_bad_arguments_fail_before_serving(capsys, args, message) -> None:
    assert main(["serve", *args]) == 1
    assert message in capsys.readouterr().err


def test_exposed_without_token_warns(capsys) -> None:
    _announce(Settings(host="0.0.0.0"))
    err = capsys.readouterr().err
    assert "warning" in err and "without a token" in err and "PACKSEQ_TOKEN" in err


@pytest.mark.parametrize("settings", [Settings(), Settings(host="::1"), Settings(host="0.0.0.0", token="t")])
def test_loopback_or_token_does_not_warn(capsys, settings) -> None:
    _announce(settings)
    err = capsys.readouterr().err
    assert "warning" not in err
    assert "packseq serving on http://" in err
