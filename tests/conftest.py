"""Shared fixtures. Real-data tests use ``boxed_root``: they skip when ``PACKSEQ_BOXED`` is unset, and fail
instead when ``PACKSEQ_REQUIRE_DATA=1`` (as in CI), so a missing dataset can never pass silently."""

from __future__ import annotations

import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def boxed_root() -> Path:
    """The real BoxED folder named by ``PACKSEQ_BOXED``."""
    value = os.environ.get("PACKSEQ_BOXED")
    required = os.environ.get("PACKSEQ_REQUIRE_DATA") == "1"
    if not value or not Path(value).is_dir():
        message = f"real BoxED data not found (PACKSEQ_BOXED={value!r})"
        if required:
            pytest.fail(message + " but PACKSEQ_REQUIRE_DATA=1")
        pytest.skip(message)
    return Path(value)


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """CLI commands cache by default: keep the tests' cache out of the user's cache folder."""
    if "PACKSEQ_CACHE" not in os.environ:
        os.environ["PACKSEQ_CACHE"] = str(tmp_path_factory.mktemp("packseq-cache"))
