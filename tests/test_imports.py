"""Lean imports (issue 11): the core commands load no optional or heavy library, and a missing extra is one
line naming the ``pip install`` that fixes it. Every check runs in a fresh interpreter."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from packseq._extras import EXTRAS

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "pandas", "pyarrow", "matplotlib", "statsmodels", "fastapi")
SCIPY_OWNERS = ("packseq.models", "packseq.markov")
"""Where a module-level scipy import may still be until branch w11b (lazy scipy in models/ and markov/) lands."""

PROBE = """
import builtins, json, sys
first = {}
real_import = builtins.__import__
def spy(name, globals=None, locals=None, fromlist=(), level=0):
    top = name.split(".")[0]
    if top in HEAVY and top not in sys.modules and top not in first:
        first[top] = [f.f_globals.get("__name__", "?") for f in _frames()]
    return real_import(name, globals, locals, fromlist, level)
def _frames():
    f = sys._getframe(2)
    while f is not None:
        yield f
        f = f.f_back
HEAVY = %r
builtins.__import__ = spy
%s
builtins.__import__ = real_import
print(json.dumps(first))
"""


def _heavy_imports(code: str) -> dict[str, list[str]]:
    """Heavy top-level packages ``code`` imports, each with the stack of modules that imported it first."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(
        [sys.executable, "-c", PROBE % (HEAVY, code)], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    import json

    return json.loads(done.stdout.strip().splitlines()[-1])


def _check(found: dict[str, list[str]]) -> None:
    scipy = found.pop("scipy", None)
    assert not found, f"heavy imports: { {k: v[:4] for k, v in found.items()} }"
    if scipy is not None:
        owner = next((m for m in scipy if m.startswith(SCIPY_OWNERS)), None)
        assert owner is not None, f"scipy imported by {scipy[:4]}"
        pytest.xfail(f"scipy still imported at module level by {owner} (made lazy by branch w11b)")


def test_import_packseq_is_lean() -> None:
    _check(_heavy_imports("import packseq"))


def test_packseq_plan_is_lean() -> None:
    code = "from packseq.cli.main import main\nrc = main(['plan', 'banana', 'apple', 'mug', '--json'])\nassert rc == 0"
    _check(_heavy_imports(code))


def test_packseq_help_is_lean() -> None:
    _check(_heavy_imports("from packseq.cli.main import main\nassert main(['--help']) == 0"))


def test_the_client_does_not_import_fastapi() -> None:
    found = _heavy_imports("import packseq.client, packseq.server.errors")
    assert "fastapi" not in found and "starlette" not in found, found


MISSING = """
import sys
for name in %r:
    sys.modules[name] = None  # what an absent package looks like to the import system
from packseq.cli.main import main
sys.exit(main(%r))
"""


@pytest.mark.parametrize(
    ("blocked", "argv", "extra"),
    [
        (("uvicorn",), ["serve", "--port", "0"], "serve"),
        (("matplotlib",), ["plot", "durations", ".", "-o", "x.png"], "plots"),
        (("statsmodels",), ["stats", "compare", "15/17", "8/16"], "study"),
        (("mujoco",), ["report", ".", "-o", "x.html", "--sim", "1"], "sim"),
        (("sklearn",), ["report", ".", "-o", "x.html", "--turing"], "turing"),
    ],
)
def test_a_missing_extra_is_one_line_naming_the_install(tmp_path: Path, blocked: tuple[str, ...], argv, extra) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(
        [sys.executable, "-c", MISSING % (blocked, argv)],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1, done.stderr
    assert len(lines) == 1, done.stderr
    assert f"pip install 'packseq[{extra}]'" in lines[0]
    assert blocked[0] in lines[0]


def test_the_client_without_httpx_names_the_serve_extra() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    code = "import sys\nsys.modules['httpx'] = None\nimport packseq.client"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode != 0
    assert "pip install 'packseq[serve]'" in done.stderr.strip().splitlines()[-1]


def test_the_extras_table_matches_pyproject() -> None:
    """Every extra require() knows is declared in pyproject.toml, and `test` installs them all."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    optional = project["optional-dependencies"]
    core = " ".join(project["dependencies"]).lower()
    dist = {"PIL": "pillow", "sklearn": "scikit-learn"}
    for extra, modules in EXTRAS.items():
        declared = " ".join(optional[extra]).lower()
        for module in modules:
            name = dist.get(module, module).lower()
            if module == "starlette":  # comes with fastapi
                continue
            assert name in declared, (extra, module)
            assert name not in core, (extra, module)
    assert "packseq[all]" in optional["test"]
    assert set(optional["all"][0].split("[")[1].rstrip("]").split(",")) == set(EXTRAS)
    for heavy in HEAVY:
        if heavy != "scipy" and heavy != "pyarrow":
            assert heavy not in core, heavy
