"""The Unity scripts in clients/unity/: they compile (Mono's ``mcs`` against stubs of the Unity API they use),
the JSON they write is what a real ``packseq serve`` accepts, and docs/unity.md points at them instead of
holding a copy.

``mcs`` comes from Debian's ``mono-mcs`` (``.ci/run`` installs it). Without it these tests skip on a developer
machine, and fail under CI (``CI`` or ``PACKSEQ_REQUIRE_DATA=1`` set), so CI can never pass without compiling.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import httpx
import pytest

from tests.fixtures.server_support import ServerProcess, write_model

ROOT = Path(__file__).resolve().parents[2]
UNITY = ROOT / "clients" / "unity"
SCRIPTS = sorted(UNITY.glob("*.cs"))
STUBS = sorted((UNITY / "stubs").glob("*.cs"))
HARNESS = Path(__file__).with_name("unity_bodies.cs")
DOC = ROOT / "docs" / "unity.md"


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        in_ci = (
            os.environ.get("CI", "").lower() not in ("", "0", "false") or os.environ.get("PACKSEQ_REQUIRE_DATA") == "1"
        )
        if in_ci:
            pytest.fail(f"{name} is missing but this is CI (.ci/run installs Debian's mono-mcs)")
        pytest.skip(f"{name} is not installed (Debian: apt-get install mono-mcs)")
    return path


def _compile(tmp_path: Path, *sources: Path, library: bool) -> tuple[Path, str]:
    out = tmp_path / ("scripts.dll" if library else "bodies.exe")
    target = ["-target:library"] if library else []
    cmd = [_tool("mcs"), *target, "-langversion:7", "-warn:4", f"-out:{out}", *map(str, sources)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    output = done.stdout + done.stderr
    assert done.returncode == 0 and out.exists(), f"mcs failed:\n{output}"
    return out, output


def test_there_are_scripts_and_stubs() -> None:
    assert {p.name for p in SCRIPTS} >= {"PackseqClient.cs", "PackingSequencer.cs"}
    assert {p.name for p in STUBS} >= {"UnityEngine.cs", "UnityEngine.Networking.cs"}


def test_the_scripts_compile_against_the_unity_stubs(tmp_path: Path) -> None:
    _, output = _compile(tmp_path, *SCRIPTS, *STUBS, library=True)
    # Unity shows the scripts' warnings in every project's console: keep them at none.
    warnings = [line for line in output.splitlines() if "warning" in line and "/stubs/" not in line]
    assert not warnings, "\n".join(warnings)


def test_the_compiler_catches_a_broken_script(tmp_path: Path) -> None:
    """The check can fail: a call the Unity API (as stubbed) does not have is a compile error."""
    broken = tmp_path / "Broken.cs"
    text = (UNITY / "PackingSequencer.cs").read_text().replace("GetComponentsInChildren<Renderer>()", "GetRenderers()")
    broken.write_text(text)
    cmd = [_tool("mcs"), "-target:library", f"-out:{tmp_path / 'b.dll'}", str(UNITY / "PackseqClient.cs"), str(broken)]
    done = subprocess.run([*cmd, *map(str, STUBS)], capture_output=True, text=True, timeout=300)
    assert done.returncode != 0 and "GetRenderers" in done.stdout + done.stderr


@pytest.fixture(scope="module")
def bodies(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """What PackseqJson writes and PackseqError reads, run under Mono with a decimal-comma culture."""
    tmp = tmp_path_factory.mktemp("unity")
    exe, _ = _compile(tmp, *SCRIPTS, *STUBS, HARNESS, library=False)
    done = subprocess.run([_tool("mono"), str(exe)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return dict(line.split("\t", 1) for line in done.stdout.splitlines())


def test_bodies_are_json_with_nulls_and_invariant_numbers(bodies: dict[str, str]) -> None:
    assert json.loads(bodies["session_default"]) == {
        "objects": ["cracker box", "Banana", "025 mug"],
        "method": None,  # the served model's default
        "max_length": 3,
        "stack_height": 0.8,
    }
    assert json.loads(bodies["placed_null"]) == {"object": "003 cracker box", "height": None}
    assert json.loads(bodies["placed_nan"])["height"] is None
    assert json.loads(bodies["placed_pose"]) == {
        "object": "025 mug",
        "height": 0.85,
        "position": [0.01, 0.05, -0.125],
        "quaternion": [0, 0.7071068, 0, 0.7071068],
    }
    assert json.loads(bodies["quoted"]) == 'a"b\\c\n\t\x01é'
    # a body that is not the service's error shape is reported, not thrown
    assert bodies["error_html"] == "http_502" and bodies["error_truncated"] == "http_500"
    assert bodies["error_none"] == "packseq 0 connection_error: Cannot connect to destination host"


def test_a_real_server_accepts_the_bodies(bodies: dict[str, str], tmp_path: Path) -> None:
    model = write_model(tmp_path / "model.json")
    headers = {"Content-Type": "application/json"}
    with ServerProcess("--model", str(model)) as server, httpx.Client(base_url=server.url, headers=headers) as http:
        created = http.post("/v1/sessions", content=bodies["session_default"])
        assert created.status_code == 201, created.text
        session = created.json()
        assert session["remaining"] == ["003 cracker box", "011 banana", "025 mug"]
        assert session["options"]["method"] is None and session["options"]["stack_height"] == 0.8
        for name in ("placed_null", "placed_height"):
            answer = http.post(f"/v1/sessions/{session['id']}/placed", content=bodies[name])
            assert answer.status_code == 200, answer.text
        state = http.get(f"/v1/sessions/{session['id']}").json()
        assert state["placed"] == [
            {"object": "003 cracker box", "height": None, "position": None, "quaternion": None},
            {"object": "011 banana", "height": 0.25, "position": None, "quaternion": None},
        ]

        again = http.post("/v1/sessions", content=bodies["session_options"])
        assert again.status_code == 201, again.text
        options = again.json()["options"]
        assert options["seed"] == 1234567890123456789 and options["max_length"] is None
        assert options["method"] == "beam-3" and options["stack_height"] == 0.5


# --- docs/unity.md ---------------------------------------------------------------------------------------


def test_the_docs_reference_the_scripts_and_quote_them_exactly() -> None:
    doc = DOC.read_text()
    for script in SCRIPTS:
        assert f"../clients/unity/{script.name}" in doc, f"docs/unity.md does not link {script.name}"
    assert ": MonoBehaviour" not in doc, "the scripts live in clients/unity/, not in the docs"
    # A C# block that starts with "// clients/unity/NAME.cs" is an excerpt: it must be in that file, verbatim.
    excerpts = re.findall(r"```csharp\n// (clients/unity/\S+\.cs)[^\n]*\n(.*?)```", doc, flags=re.S)
    assert excerpts
    for path, code in excerpts:
        source = (ROOT / path).read_text()
        lines = [line.strip() for line in code.strip().splitlines() if line.strip() and line.strip() != "..."]
        for line in lines:
            assert line in source, f"docs/unity.md quotes {line!r}, which is not in {path}"
