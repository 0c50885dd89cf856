"""The synthetic dataset and the model trained on it, shared by the tests/study/ files (one copy per module)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.fixtures.study_support import make_dataset, make_model


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """``(dataset folder, model file)``: module-scoped, so a test module that writes into them affects only itself."""
    root = tmp_path_factory.mktemp("study-data")
    dataset = make_dataset(root / "Dataset")
    return dataset, make_model(dataset, root / "model.json")
