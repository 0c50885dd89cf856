"""Every public module says what it exports, and everything exported exists and is documented."""

from __future__ import annotations

import ast
import importlib
import inspect
import itertools
import re
from pathlib import Path

import pytest

import packseq

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "packseq"
PENDING: dict[str, str] = {}
"""Modules another branch of issue 11 is rewriting: their ``__all__`` lands with that branch."""


def _public_modules() -> list[str]:
    names = []
    for path in sorted(SRC.rglob("*.py")):
        parts = path.relative_to(SRC.parent).with_suffix("").parts
        if any(p.startswith("_") and p != "__init__" for p in parts):
            continue
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def _isort_key(name: str) -> tuple[int, str]:
    """RUF022's order: SCREAMING_CASE, then CamelCase, then the rest."""
    if name.isupper() and len(name) > 1:
        return 0, name
    return (1 if name[0].isupper() else 2), name


def _documented_constants(module: object) -> set[str]:
    """Module-level names followed by an attribute docstring (the ``\"\"\"...\"\"\"`` after an assignment)."""
    source = inspect.getsource(module)  # type: ignore[arg-type]
    body = ast.parse(source).body
    out: set[str] = set()
    for node, following in itertools.pairwise(body):
        if not (isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant)):
            continue
        if isinstance(node, ast.Assign):
            out.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.add(node.target.id)
    return out


def _module_names() -> list[object]:
    params = []
    for name in _public_modules():
        owner = next((k for k in PENDING if name == k or name.startswith(k + ".")), None)
        marks = [pytest.mark.xfail(reason=f"until {PENDING[owner]} lands", strict=False)] if owner else []
        params.append(pytest.param(name, marks=marks, id=name))
    return params


@pytest.mark.parametrize("name", _module_names())
def test_every_public_module_exports_documented_names(name: str) -> None:
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    assert isinstance(exported, list), f"{name} has no __all__"
    assert len(set(exported)) == len(exported), f"{name}.__all__ repeats a name"
    constants = _documented_constants(module)
    undocumented = []
    for member in exported:
        assert hasattr(module, member), f"{name}.__all__ names {member!r}, which does not exist"
        value = getattr(module, member)
        if inspect.isclass(value) or inspect.isroutine(value):
            if not (value.__doc__ or "").strip():
                undocumented.append(member)
        elif (
            member not in constants
            and member != "__version__"
            and not inspect.ismodule(value)
            and not _documented_where_defined(module, member)  # a re-exported constant: documented at home
        ):
            undocumented.append(member)
    assert not undocumented, f"{name}: no docstring for {undocumented}"


def _documented_where_defined(module: object, member: str, depth: int = 0) -> bool:
    """Whether a module ``module`` imports ``member`` from (or one it re-exports from) documents it."""
    if depth > 3:
        return False
    tree = ast.parse(inspect.getsource(module))  # type: ignore[arg-type]
    for node in ast.walk(tree):
        if not (isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("packseq")):
            continue
        if any(a.name in (member, "*") for a in node.names):
            home = importlib.import_module(node.module)
            if member in _documented_constants(home) or _documented_where_defined(home, member, depth + 1):
                return True
    return False


def test_packseq_all_is_sorted_and_is_the_documented_list() -> None:
    assert packseq.__all__ == sorted(packseq.__all__, key=_isort_key)
    table = (ROOT / "docs" / "api.md").read_text()
    documented = re.findall(r"^\| `([^`]+)` \|", table, flags=re.M)
    assert documented == packseq.__all__


def test_packseq_names_load_lazily() -> None:
    for name in packseq.__all__:
        assert getattr(packseq, name) is not None
    assert packseq.evaluate is packseq.evaluate_dataset
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = packseq.nope  # type: ignore[attr-defined]
