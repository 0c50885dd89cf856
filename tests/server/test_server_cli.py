"""``packseq serve``: argument checks before anything binds, and the warning for exposed token-less serving."""

from __future__ import annotations

import socket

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


def test_the_banner_names_the_models_provenance(capsys) -> None:
    from packseq.modelfile import load_model

    model = load_model(None)
    _announce(Settings(), model)
    err = capsys.readouterr().err
    p = model.provenance
    assert f"model: trained on {p['sequences']} sequences from {p['source']}" in err
    assert p["content_hash"][:19] in err and "default method attributes" in err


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
    # /docs serves Swagger UI's files itself (packseq.server.docs), so the banner can say it works offline
    assert "/openapi.json" in err and "/docs (served locally" in err


def test_busy_port_is_one_error_line_before_the_banner(capsys) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["serve", "--port", str(port)]) == 1
    err = capsys.readouterr().err
    assert err == f"error: cannot listen on 127.0.0.1:{port}: address already in use\n"


def test_host_that_is_not_this_machine_is_one_error_line(capsys) -> None:
    assert main(["serve", "--host", "192.0.2.1"]) == 1  # TEST-NET-1: never an address of this machine
    err = capsys.readouterr().err
    assert err.startswith("error: cannot listen on 192.0.2.1:8000: ") and "serving" not in err
    assert err.count("\n") == 1
