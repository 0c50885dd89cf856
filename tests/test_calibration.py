"""Calibrated sampling temperatures (issue 13): chosen by grouped held-out likelihood, stored, used, optional."""

from __future__ import annotations

import json

import numpy as np
import pytest

from packseq.calibration import TEMPERATURES, calibrate_temperatures, tempered_nll
from packseq.errors import ModelError
from packseq.modelfile import dumps_model, loads_model
from packseq.planning.planner import Planner
from tests.fixtures.factories import write_dataset


def test_the_likelihood_picks_the_temperature_that_generated_the_choices() -> None:
    rng = np.random.default_rng(0)
    steps = []
    for _ in range(4000):
        logits = np.log(rng.dirichlet(np.ones(5)))
        p = np.exp(logits / 2.0)
        p /= p.sum()
        steps.append((logits, int(rng.choice(5, p=p))))
    best = TEMPERATURES[int(np.argmin(tempered_nll(steps)))]
    assert 1.7 < best < 2.4


def test_train_stores_the_temperatures_and_plan_uses_them(tmp_path) -> None:
    from packseq.cli.main import main

    ds = write_dataset(tmp_path / "ds", participants=6, scenes_per_participant=3, seed=2)
    out = tmp_path / "m.json"
    assert main(["train", str(ds), "-o", str(out), "--families", "position,vmm"]) == 0
    doc = json.loads(out.read_text())
    assert set(doc["temperatures"]) == {"position", "vmm"}
    assert all(0.25 <= t <= 4 for t in doc["temperatures"].values())
    model = loads_model(out.read_bytes())
    assert Planner(model, method="vmm", sample=True).temperature == doc["temperatures"]["vmm"]
    bare = tmp_path / "bare.json"
    assert main(["train", str(ds), "-o", str(bare), "--families", "position", "--no-calibrate"]) == 0
    assert "temperatures" not in json.loads(bare.read_text())  # and such a file loads as before
    assert Planner(loads_model(bare.read_bytes()), method="position", sample=True).temperature == 1.0


def test_a_bad_temperatures_section_is_refused(tmp_path) -> None:
    from tests.fixtures.server_support import make_model

    doc = json.loads(dumps_model(make_model()))
    doc["temperatures"] = {"vmm": 0}
    with pytest.raises(ModelError, match=r"temperatures\['vmm'\]"):
        loads_model(json.dumps(doc))


def test_too_few_groups_calibrate_nothing() -> None:
    assert calibrate_temperatures([("a", "b")] * 4, [1, 1, 2, 2], ["position"], folds=3) == {}
