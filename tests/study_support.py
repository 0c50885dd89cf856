"""Helpers shared by the tests/test_study_*.py files: a synthetic dataset, a model trained on it, a study."""

from __future__ import annotations

from pathlib import Path

from factories import write_dataset
from packseq.data import Dataset
from packseq.modelfile import save_model
from packseq.study import StudyStore, create_study
from packseq.training import train_model

CONDITIONS = "real,random,beam-n,beam-3"


def make_dataset(root: Path) -> Path:
    """16 valid synthetic scenes (4 participants x 4 scenes)."""
    return write_dataset(root, participants=4, scenes_per_participant=4, seed=3)


def make_model(dataset: Path, path: Path) -> Path:
    """A model file trained on the synthetic dataset."""
    save_model(train_model(Dataset.open(dataset).orders(), source="synthetic test data"), path)
    return path


def make_study(
    db: Path, dataset: Path, model: Path, *, trials: int = 4, conditions: str = CONDITIONS, seed: int = 7, **options
) -> StudyStore:
    """A study database with ``trials`` trials per condition."""
    return create_study(
        db, scenes=dataset, conditions=conditions, trials_per_condition=trials, model=model, seed=seed, **options
    )
