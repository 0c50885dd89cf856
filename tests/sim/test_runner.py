"""``packseq.sim.runner``: method names (``METHOD-sample``), per-scene seeds, and compare with a sampled method."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from packseq.errors import InputError
from packseq.modelfile import default_model
from packseq.sim.runner import check_method, order_for, scene_seed, split_method

OBJECTS = ["bleach cleanser", "cracker box", "banana", "mug", "apple", "bread", "tomato soup can", "strawberry"]


def test_method_names() -> None:
    families = sorted(default_model().families)
    assert split_method("Attributes-Sample") == ("attributes", True)
    assert split_method("sample") == ("sample", False)  # the chain's own sampling decoder
    assert check_method("attributes-sample", families) == "attributes-sample"
    assert check_method("beam-3-sample", families) == "beam-3-sample"
    assert check_method("human", families) == "human" and check_method("heavy-first", families) == "heavy-first"
    for bad, message in (
        ("random-sample", "no sampled variant"),
        ("human-sample", "no sampled variant"),
        ("nope-sample", "unknown method"),
    ):
        with pytest.raises(InputError, match=message):
            check_method(bad, families)


def test_scene_seeds_are_stable_and_differ_between_scenes() -> None:
    assert scene_seed(0, "p1_s1") == scene_seed(0, "p1_s1")
    seeds = {scene_seed(0, f"p{p}_s{s}") for p in range(1, 20) for s in (1, 2)}
    assert len(seeds) == 38 and scene_seed(1, "p1_s1") != scene_seed(0, "p1_s1")
    assert all(0 <= s < 2**63 for s in seeds)


def test_a_sampled_order_reproduces_from_its_seed_and_differs_across_seeds() -> None:
    model = default_model()
    first = order_for("attributes-sample", OBJECTS, model, seed=scene_seed(0, "p1_s1"))
    assert sorted(first) == sorted(model.resolve(o) for o in OBJECTS)
    assert order_for("attributes-sample", OBJECTS, model, seed=scene_seed(0, "p1_s1")) == first
    drawn = {tuple(order_for("attributes-sample", OBJECTS, model, seed=scene_seed(0, f"p{i}_s1"))) for i in range(8)}
    assert len(drawn) > 1  # a sampler, not the deterministic order
    deterministic = order_for("attributes", OBJECTS, model, seed=scene_seed(0, "p1_s1"))
    assert all(order_for("attributes", OBJECTS, model, seed=s) == deterministic for s in (1, 2))


def test_compare_runs_a_sampled_method_and_reproduces(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``attributes-sample`` from the issue's method list runs; the same seed gives the same table, with any --jobs."""
    pytest.importorskip("mujoco")
    from packseq.cli.main import main
    from tests.fixtures.factories import write_dataset

    ds = write_dataset(tmp_path / "ds", participants=2, scenes_per_participant=1, seed=3)
    argv = ["sim", "compare", str(ds), "--methods", "attributes-sample,random-sample,attributes", "--json"]
    docs = []
    for jobs in ("1", "2"):
        assert main([*argv, "--jobs", jobs, "--no-progress"]) == 0
        docs.append(json.loads(capsys.readouterr().out))
    first, again = docs
    assert list(first["methods"]) == ["attributes-sample", "attributes"]
    assert "no sampled variant" in first["skipped"]["random-sample"]
    assert first["methods"]["attributes-sample"]["episodes"] == first["scenes"] == 2
    assert first["seed"] == 0 and first["model"] == "packaged"
    for name in first["methods"]:
        for key in ("success", "displacement_cm", "fill", "compactness"):
            assert first["methods"][name][key] == again["methods"][name][key], (name, key)
