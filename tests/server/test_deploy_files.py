"""deploy/: the Dockerfile and the compose file parse, and run ``packseq serve`` with options it has."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest
import typer

ROOT = Path(__file__).resolve().parents[2]
DEPLOY = ROOT / "deploy"
INSTRUCTIONS = {
    "FROM", "RUN", "CMD", "LABEL", "EXPOSE", "ENV", "ADD", "COPY", "ENTRYPOINT", "VOLUME", "USER", "WORKDIR",
    "ARG", "ONBUILD", "STOPSIGNAL", "HEALTHCHECK", "SHELL",
}  # fmt: skip


def dockerfile() -> list[tuple[str, str]]:
    """``(instruction, arguments)`` with continuation lines joined and comments dropped."""
    text = re.sub(r"\\\n", " ", (DEPLOY / "Dockerfile").read_text())
    out = []
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            word, _, rest = line.strip().partition(" ")
            out.append((word, rest.strip()))
    return out


def serve_options() -> set[str]:
    from packseq.cli.main import app

    serve = typer.main.get_command(app).commands["serve"]  # type: ignore[attr-defined]
    return {opt for p in serve.params for opt in p.opts}


def check_serve_args(args: list[str]) -> None:
    known = serve_options()
    for arg in args:
        if arg.startswith("-"):
            assert arg in known, f"{arg} is not an option of packseq serve"


def test_dockerfile_parses_and_serves_with_redis_sessions() -> None:
    lines = dockerfile()
    assert lines[0][0] == "FROM"
    assert all(word in INSTRUCTIONS for word, _ in lines), [w for w, _ in lines if w not in INSTRUCTIONS]
    for word, rest in lines:
        if word == "COPY":
            *sources, _ = shlex.split(rest)
            for source in sources:
                assert (ROOT / source).exists(), f"COPY {source}: not in the build context"
    entry = json.loads(next(rest for word, rest in lines if word == "ENTRYPOINT"))
    cmd = json.loads(next(rest for word, rest in lines if word == "CMD"))
    assert entry[:2] == ["packseq", "serve"]
    check_serve_args(entry[2:] + cmd)
    assert "--sessions" in cmd and cmd[cmd.index("--sessions") + 1].startswith("redis://redis:")
    installs = " ".join(rest for word, rest in lines if word == "RUN")
    extras = re.search(r"'\.\[([a-z,]+)\]'", installs)
    assert extras and "redis" in extras.group(1).split(",")
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert re.search(r"^redis = \[", pyproject, re.M), "the Dockerfile installs an extra pyproject.toml lacks"


def test_compose_runs_two_servers_on_one_redis_behind_a_proxy() -> None:
    yaml = pytest.importorskip("yaml")
    doc = yaml.safe_load((DEPLOY / "compose.yaml").read_text())
    services = doc["services"]
    servers = [name for name, s in services.items() if "build" in s]
    assert len(servers) >= 2
    redis_name = next(name for name, s in services.items() if str(s.get("image", "")).startswith("redis"))
    for name in servers:
        s = services[name]
        assert (DEPLOY / s["build"]["context"] / s["build"]["dockerfile"]).resolve() == DEPLOY / "Dockerfile"
        check_serve_args(s["command"])
        url = s["command"][s["command"].index("--sessions") + 1]
        assert url.startswith(f"redis://{redis_name}:"), url
        assert redis_name in s["depends_on"]
        assert any(v.endswith(":/models:ro") for v in s["volumes"])
        assert "PACKSEQ_TOKEN" in s["environment"]
    proxy = next(s for s in services.values() if str(s.get("image", "")).startswith("caddy"))
    caddyfile = (DEPLOY / "Caddyfile").read_text()
    assert any(v.startswith("./Caddyfile:") for v in proxy["volumes"])
    for name in servers:
        assert f"{name}:8000" in caddyfile


def _hadolint() -> str:
    import shutil

    found = shutil.which("hadolint")
    if found is None:
        pytest.skip("hadolint is not installed (pip install 'packseq[lint]'); the parse checks above still ran")
    return found


def test_hadolint_passes_the_dockerfile_and_fails_a_bad_one(tmp_path: Path) -> None:
    import subprocess

    hadolint = _hadolint()
    ok = subprocess.run([hadolint, "--failure-threshold", "info", str(DEPLOY / "Dockerfile")], capture_output=True)
    assert ok.returncode == 0, ok.stdout.decode() + ok.stderr.decode()
    bad = tmp_path / "Dockerfile"
    bad.write_text("FROM python:latest\nRUN apt-get update && apt-get install -y curl\nUSER root\n")
    failed = subprocess.run([hadolint, str(bad)], capture_output=True, text=True)
    assert failed.returncode == 1 and "DL3007" in failed.stdout and "DL3002" in failed.stdout  # really linting
