"""Optional dependencies: import one, or fail with the one ``pip install`` line that fixes it.

``pip install packseq`` gives reading the data, training, planning and the CLI. The rest is in extras
(pyproject.toml): ``data`` (pandas: ``to_frame``, CSV/Parquet export and sequence tables), ``plots``
(matplotlib, pillow), ``study`` (statsmodels), ``serve`` (FastAPI, uvicorn, httpx, ...), ``sim`` (MuJoCo,
Gymnasium, imageio), ``all``.
Code that needs one calls :func:`require` at the point of use, never at module level, so a missing extra
costs only the command that needs it.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from packseq.errors import PackseqError

EXTRAS: dict[str, tuple[str, ...]] = {
    "data": ("pandas",),
    "plots": ("matplotlib", "PIL"),
    "study": ("statsmodels",),
    "serve": ("fastapi", "starlette", "uvicorn", "httpx", "pydantic"),
    "view": ("rerun",),
    "duckdb": ("duckdb",),
    "spark": ("pyspark",),
    "redis": ("redis",),
    "sim": ("mujoco", "gymnasium", "imageio"),
    "turing": ("sklearn",),
}
"""Extra -> the top-level modules it provides (kept in step with pyproject.toml by tests/test_imports.py)."""


class MissingExtraError(PackseqError, ImportError):
    """An optional dependency is not installed; the message names the ``pip install`` to run."""


def require(extra: str, module: str, *, feature: str | None = None) -> ModuleType:
    """Import ``module`` (from the extra ``extra``) or raise :class:`MissingExtraError` naming the install.

    ``feature`` says what needed it (``"packseq serve"``); only the module itself (or its top-level package)
    being absent counts as missing: a broken install of it re-raises the original ImportError.
    """
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r} (known: {', '.join(EXTRAS)})")
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        missing = exc.name or ""
        if missing.split(".")[0] != module.split(".")[0]:
            raise
        what = feature or "this"
        raise MissingExtraError(
            f"{what} needs {module.split('.')[0]}, which is not installed: run pip install 'packseq[{extra}]'"
        ) from None
