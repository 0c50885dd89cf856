"""Placement methods on synthetic scenes: what each baseline picks, what the learned model learns, its file section,
feasibility, and ``packseq evaluate --placements``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_ROTATION_WORLD, BOX_WIDTH_M
from packseq.data.faces import face_rotation, footprint, geometry, raw_face
from packseq.data.heightmap import BoxState, PlacedObject, Step, dataset_steps, place
from packseq.errors import ModelError, NotFittedError, UnknownObjectError
from packseq.placement import CentreBaseline, LearnedPlacement, LowestSpotBaseline, TypeMeanBaseline, fit_all
from packseq.placement.candidates import HALF_X, HALF_Z, HEIGHT_MARGIN_M, layout
from packseq.placement.evaluation import feasible, pose_exists
from packseq.placement.learned import _bandwidth
from tests.fixtures.factories import write_scene

UP = BOX_ROTATION_WORLD @ face_rotation("+y", 0.0)
CORNER = (0.7, 0.0, -0.6)
"""Where the synthetic people always put the apple (normalised): the +x, -z corner region."""


@pytest.fixture(scope="module")
def corner_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Six people, two scenes each: a cracker box anywhere, then an apple near one corner, then a sugar box."""
    root = tmp_path_factory.mktemp("corner")
    rng = np.random.default_rng(0)
    for p in range(1, 7):
        for s in (1, 2):
            jitter = rng.normal(0, 0.05, size=3) * [1, 0, 1]
            places = [
                ([-0.6 + rng.normal(0, 0.05), 0.0, 0.3 + rng.normal(0, 0.05)], UP),
                (np.add(CORNER, jitter).tolist(), UP),
                ([rng.uniform(-0.2, 0.2), 0.0, rng.uniform(-0.2, 0.2)], UP),
            ]
            write_scene(root, p, s, order=["003 cracker box", "013 apple", "004 sugar box"], places=places)
    return root


@pytest.fixture(scope="module")
def scenes(corner_root: Path) -> list:
    return list(Dataset.open(corner_root))


@pytest.fixture(scope="module")
def fitted(scenes: list) -> dict:
    return fit_all(scenes)


def test_unfitted_methods_raise_not_fitted() -> None:
    for cls in (CentreBaseline, TypeMeanBaseline, LowestSpotBaseline, LearnedPlacement):
        with pytest.raises(NotFittedError):
            cls().suggest("013 apple", BoxState())
    with pytest.raises(ValueError, match="decision"):
        LearnedPlacement(decision="best")
    assert issubclass(NotFittedError, ValueError) and issubclass(NotFittedError, AttributeError)


def test_hyperparameters_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        LearnedPlacement(1.0)  # type: ignore[misc]


def test_centre_baseline_goes_to_the_middle(fitted: dict) -> None:
    s = fitted["centre"].suggest("013 apple", BoxState())
    assert abs(s.centre[0]) < 0.01 and abs(s.centre[2]) < 0.01


def test_type_mean_goes_where_people_put_the_type_on_average(fitted: dict, scenes: list) -> None:
    m = fitted["type-mean"]
    s = m.suggest("013 apple", BoxState())
    assert np.linalg.norm(s.centre[[0, 2]] - m.mean_centre_["013 apple"][[0, 2]]) < 0.01


def test_lowest_spot_fills_an_empty_box_from_the_bottom_left(fitted: dict) -> None:
    m = fitted["lowest-spot"]
    s = m.suggest("004 sugar box", BoxState())
    g = m.geometry_of("004 sugar box")
    obj = place(g, s.position, s.rotation)
    corners = obj.corners()
    assert s.feasible and corners[:, 0].min() == pytest.approx(-BOX_WIDTH_M / 2, abs=0.012)
    assert corners[:, 2].min() == pytest.approx(-BOX_LENGTH_M / 2, abs=0.012)
    assert obj.bottom == pytest.approx(0.0, abs=1e-6)


def test_lowest_spot_avoids_what_is_already_there(fitted: dict) -> None:
    m = fitted["lowest-spot"]
    state = BoxState()
    g = m.geometry_of("003 cracker box")
    for x in (-0.12, -0.05):  # two cracker boxes lying flat over the left part of the floor
        rot = face_rotation("+y", 0.0)
        state.add(place(g, [x, 0.0, 0.0], rot))
    s = m.suggest("013 apple", state)
    apple = place(m.geometry_of("013 apple"), s.position, s.rotation)
    assert apple.bottom == pytest.approx(0.0, abs=1e-6)  # found bare floor
    assert feasible(apple, state.placed)


def test_learned_model_learns_the_corner(fitted: dict) -> None:
    m = fitted["learned"]
    s = m.suggest("013 apple", BoxState())
    target = np.array(CORNER) * [BOX_WIDTH_M / 2, 0, BOX_LENGTH_M / 2]
    assert np.linalg.norm(s.centre[[0, 2]] - target[[0, 2]]) < 0.04
    centre = fitted["centre"].suggest("013 apple", BoxState())
    assert np.linalg.norm(centre.centre[[0, 2]] - target[[0, 2]]) > 0.08  # the test could fail


@pytest.mark.parametrize("name", ["learned", "learned-mean", "learned-mode"])
def test_learned_suggestions_are_feasible_whenever_any_pose_is(fitted: dict, scenes: list, name: str) -> None:
    m = fitted[name]
    steps = dataset_steps(scenes, m.geometries_)
    checked = 0
    for step in steps:
        s = m.suggest(step.object, step.state)
        obj = place(m.geometry_of(step.object), s.position, s.rotation)
        assert s.feasible and feasible(obj, step.state.placed)
        assert obj.top <= BOX_HEIGHT_M + HEIGHT_MARGIN_M + 1e-9
        checked += 1
    assert checked == len(steps) > 0


def test_mean_decision_sits_between_two_modes(tmp_path: Path) -> None:
    """People split between two corners: the mode picks one corner, the mean decision the middle between them."""
    for p in range(1, 9):
        x = -0.7 if p % 2 else 0.7
        write_scene(tmp_path, p, 1, order=["013 apple"], places=[([x, 0.0, -0.6], UP)])
    mode = LearnedPlacement(decision="mode").fit(list(Dataset.open(tmp_path)))
    a = mode.suggest("013 apple", BoxState())
    b = mode.with_decision("mean").suggest("013 apple", BoxState())
    assert abs(a.centre[0]) > 0.08 and abs(b.centre[0]) < 0.03
    assert b.centre[2] < -0.03 and a.centre[2] < -0.03  # both on the side people used


def test_median_decision_stays_with_the_majority(tmp_path: Path) -> None:
    """Six people use one corner, two the opposite one: the mean decision is pulled towards the middle,
    the default (median) decision stays near the majority's corner."""
    for p in range(1, 9):
        x = 0.7 if p % 4 == 0 else -0.7
        write_scene(tmp_path, p, 1, order=["013 apple"], places=[([x, 0.0, -0.6], UP)])
    model = LearnedPlacement().fit(list(Dataset.open(tmp_path)))
    assert model.decision == "median" and model.name == "learned"
    median = model.suggest("013 apple", BoxState())
    mean = model.with_decision("mean").suggest("013 apple", BoxState())
    assert median.centre[0] < mean.centre[0] - 0.01 and median.centre[0] < -0.085
    assert median.feasible and mean.feasible


def test_full_box_is_reported_not_hidden(fitted: dict) -> None:
    m = fitted["learned"]
    state = BoxState()
    top = BOX_HEIGHT_M + HEIGHT_MARGIN_M - 0.01  # a slab over the whole floor: no room for anything
    half = np.array([BOX_WIDTH_M / 2, top / 2, BOX_LENGTH_M / 2])
    state.add(PlacedObject("slab", np.zeros(3), np.eye(3), np.array([0.0, top / 2, 0.0]), half))
    s = m.suggest("003 cracker box", state)
    assert not s.feasible
    assert not feasible(place(m.geometry_of("003 cracker box"), s.position, s.rotation), state.placed)
    scores = m.face_scores("003 cracker box", state)
    assert s.face == max(scores, key=lambda f: scores[f])  # nothing fits: the face a person would most likely try
    step = Step("full", 1, 0, "003 cracker box", s.position, s.rotation, state, np.zeros(3))
    assert not pose_exists(m, step) and pose_exists(
        m, Step("empty", 1, 0, "003 cracker box", s.position, s.rotation, BoxState(), np.zeros(3))
    )


def test_scores_equal_features_times_weights(fitted: dict, scenes: list) -> None:
    m = fitted["learned"]
    for step in dataset_steps(scenes, m.geometries_)[:6]:
        slow = m._scored(step.object, step.state, m._faces(step.object))
        fast = m.scores(step.object, step.state)
        diffs = np.concatenate([(f @ m.weights_ - s).ravel() for (_, _, _, f), (_, s) in zip(slow, fast, strict=True)])
        assert np.ptp(diffs) < 1e-9  # equal up to one constant shared by every candidate


def test_model_section_round_trips(fitted: dict, scenes: list) -> None:
    m = fitted["learned"]
    doc = json.loads(json.dumps(m.to_dict()))
    again = LearnedPlacement.from_dict(doc)
    for step in dataset_steps(scenes, m.geometries_)[:9]:
        a, b = m.suggest(step.object, step.state), again.suggest(step.object, step.state)
        assert np.allclose(a.position, b.position) and a.face == b.face


def test_model_section_for_another_box_is_refused(fitted: dict) -> None:
    doc = fitted["learned"].to_dict()
    doc["box_m"] = [0.5, 0.2, 0.3]
    with pytest.raises(ModelError, match="box_m"):
        LearnedPlacement.from_dict(doc)
    with pytest.raises(ModelError, match="schema"):
        LearnedPlacement.from_dict({"schema": "other/9"})


def test_unknown_object_names_the_object(fitted: dict) -> None:
    with pytest.raises(UnknownObjectError, match="spaceship"):
        fitted["learned"].suggest("999 spaceship", BoxState())


def test_suggestion_json_has_a_unit_quaternion(fitted: dict) -> None:
    out = fitted["learned"].suggest("013 apple", BoxState()).to_json()
    assert set(out) >= {"object", "position", "quaternion", "face", "height"}
    assert np.linalg.norm(out["quaternion"]) == pytest.approx(1.0, abs=1e-5)


def test_geometry_of_an_unseen_type_comes_from_the_attribute_file(fitted: dict) -> None:
    g = fitted["learned"].geometry_of("017 orange")
    assert g.extents_m == geometry("017 orange").extents_m


def test_evaluate_placements_cli(corner_root: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    report = tmp_path / "placements.md"
    code = main(["evaluate", str(corner_root), "--placements", "--folds", "3", "--json", "--report", str(report)])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result["methods"]) == {"centre", "type-mean", "lowest-spot", "learned", "learned-mean", "learned-mode"}
    assert result["targets"]["learned"]["best_baseline"] in {"centre", "type-mean", "lowest-spot"}
    learned = result["methods"]["learned"]
    assert learned["n"] == 36 and learned["feasible"]["value"] == 1.0
    lo, hi = learned["error_cm_median"]["ci95"]
    assert lo <= learned["error_cm_median"]["value"] <= hi
    assert "| learned |" in report.read_text()
    assert main(["evaluate", str(corner_root), "--placements", "--folds", "3"]) == 0
    assert "placements" in capsys.readouterr().out


def test_model_file_carries_the_placement_section(fitted: dict, scenes: list, tmp_path: Path) -> None:
    from packseq.modelfile import load_model, model_to_dict, save_model
    from packseq.training import train_model

    model = train_model([s.order for s in scenes], families=[])
    assert "placement" not in model_to_dict(model)  # without it the file is as before
    plain = load_model(save_model(model, tmp_path / "plain.json"))
    assert plain.placement is None
    model.placement = fitted["learned"]
    again = load_model(save_model(model, tmp_path / "with.json"))
    state = BoxState()
    assert np.allclose(
        again.placement.suggest("013 apple", state).position, fitted["learned"].suggest("013 apple", state).position
    )
    doc = json.loads((tmp_path / "with.json").read_text())
    doc["placement"]["weights"] = "heavy"
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="placement"):
        load_model(tmp_path / "bad.json")


def test_train_placements_cli_writes_the_section(corner_root: Path, tmp_path: Path, capsys) -> None:
    from packseq.modelfile import load_model

    out = tmp_path / "m.json"
    assert main(["train", str(corner_root), "-o", str(out), "--families", "none", "--placements", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["placement"]["scenes"] == 12
    model = load_model(out)
    assert model.placement is not None and model.placement.provenance_["source"] == corner_root.name

    args = ["plan", "apple", "cracker box", "sugar box", "--model", str(out), "--method", "greedy", "--placements"]
    assert main([*args, "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    poses = plan["placements"]
    assert [p["object"] for p in poses] == plan["plan"] and len(poses) == 3
    for p in poses:
        assert set(p) >= {"object", "position", "quaternion", "face", "height"}
        assert np.linalg.norm(p["quaternion"]) == pytest.approx(1.0, abs=1e-5)
    heights = [p["height"] for p in poses]
    assert heights == sorted(heights)  # the fill height after each object never goes down
    assert main(args) == 0 and "where each object goes" in capsys.readouterr().out


def test_plan_placements_without_a_section_is_one_line(corner_root: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "m.json"
    assert main(["train", str(corner_root), "-o", str(out), "--families", "none", "--json"]) == 0
    capsys.readouterr()
    assert main(["plan", "apple", "--model", str(out), "--placements"]) == 1
    err = capsys.readouterr().err.strip()
    assert "no placement section" in err and "\n" not in err and "Traceback" not in err


def test_evaluate_placements_refuses_order_options(corner_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", str(corner_root), "--placements", "--methods", "beam"]) == 1
    assert "--methods does not apply to --placements" in capsys.readouterr().err


def _edge_habit_root(root: Path) -> Path:
    """Sugar box, then cracker box. Six people stand both upright; three lay both on their edge; four stand the
    sugar box upright and lay the cracker box on its side. The cracker box's edge is rarer than its side."""
    sugar, cracker = geometry("004 sugar box"), geometry("003 cracker box")

    def world(g: object, face: str) -> list:
        return (BOX_ROTATION_WORLD @ face_rotation(g.canonical_raw(face), 0.0)).tolist()  # type: ignore[attr-defined]

    habits = [("upright", "upright")] * 6 + [("on its edge", "on its edge")] * 3 + [("upright", "on its side")] * 4
    for p, (first, second) in enumerate(habits, start=1):
        places = [([-0.5, 0.0, -0.5], world(sugar, first)), ([0.4, 0.0, 0.4], world(cracker, second))]
        write_scene(root, p, 1, order=["004 sugar box", "003 cracker box"], places=places)
    return root


def test_face_model_follows_the_persons_habit_for_that_face(tmp_path: Path) -> None:
    """Whoever laid the sugar box on its edge gets the cracker box on its edge too, though across people the
    cracker box's side is more common than its edge; with the sugar box upright, no edge."""
    scenes = list(Dataset.open(_edge_habit_root(tmp_path)))
    sizes = {k: geometry(k) for k in ("004 sugar box", "003 cracker box")}  # the face names the scenes were written in
    m = LearnedPlacement().fit(scenes, geometries=sizes)
    by_person = {s.participant: s for s in dataset_steps(scenes, m.geometries_) if s.object == "003 cracker box"}
    prior = m.face_prior_["003 cracker box"]
    assert prior["on its side"] > prior["on its edge"]
    edge, upright = by_person[7].state, by_person[1].state  # the sugar box on its edge / upright
    assert m.suggest("003 cracker box", edge).face == "on its edge"
    assert m.suggest("003 cracker box", upright).face != "on its edge"
    assert m.face_model_["weights"][2] > 0
    # without the same-face share, the person's habit lifts the commoner side (a new face model: face scores are
    # kept per box state for the fitted face model they came from)
    m.face_model_ = {**m.face_model_, "weights": [*m.face_model_["weights"][:2], 0.0]}
    assert m.suggest("003 cracker box", edge).face != "on its edge"


def test_section_written_before_keeps_its_old_behaviour(fitted: dict, scenes: list) -> None:
    """A section written before the same-face share, the chosen bandwidths and the height spread (two face
    weights, no ``face_mean``, ``bandwidth`` or height ``sd``) scores faces as it did and uses Scott's rule."""
    m = fitted["learned"]
    doc = json.loads(json.dumps(m.to_dict()))
    assert doc["bandwidth"] and "sd" in doc["height_model"]
    del doc["face_model"]["face_mean"], doc["bandwidth"], doc["height_model"]["sd"]
    doc["face_model"]["weights"] = [0.8, -0.1]
    old = LearnedPlacement.from_dict(doc)
    for step in dataset_steps(scenes, m.geometries_)[:6]:
        faces = old.faces_by_prior(step.object)
        prior = old.face_prior_[step.object]
        placed = [old.geometries_[p.object].raw_face_name(raw_face(p.rotation)) for p in step.state.placed]
        off = [f != old.faces_by_prior(p.object)[0] for f, p in zip(placed, step.state.placed, strict=True)]
        share = float(np.mean(off)) if off else old.face_model_["mean_share"]
        lift = 0.8 * (share - old.face_model_["mean_share"]) - 0.1 * 10 * float(step.state.core.mean())
        expected = {f: np.log(prior[f]) + (lift if n else 0.0) for n, f in enumerate(faces)}
        got = old.face_scores(step.object, step.state)
        assert got.keys() == expected.keys() and all(abs(got[f] - expected[f]) < 1e-9 for f in faces)
    pts = old.points_["013 apple"]
    scott = np.maximum(pts.std(axis=0) * len(pts) ** (-1 / 6), 0.01)
    kx = np.exp(-0.5 * ((HALF_X[:, None] - pts[None, :, 0]) / scott[0]) ** 2)
    kz = np.exp(-0.5 * ((HALF_Z[:, None] - pts[None, :, 1]) / scott[1]) ** 2)
    dens = (kx @ kz.T) / (len(pts) * 2 * np.pi * scott[0] * scott[1])
    grid = old._density("013 apple")
    assert grid is not None
    assert np.allclose(grid, np.log(0.95 * dens + 0.05 / (BOX_WIDTH_M * BOX_LENGTH_M)))
    assert "sd" not in old.height_model_ and not old.bandwidth_


def test_section_without_the_corner_feature_scores_it_as_zero(fitted: dict, scenes: list) -> None:
    """A section from before ``corner_dm`` (eleven features) loads with that weight 0; other lists are refused."""
    m = fitted["learned"]
    doc = json.loads(json.dumps(m.to_dict()))
    assert doc["features"][-1] == "corner_dm"
    doc["features"], doc["weights"] = doc["features"][:-1], doc["weights"][:-1]
    old = LearnedPlacement.from_dict(doc)
    assert old.weights_[-1] == 0.0 and np.array_equal(old.weights_[:-1], m.weights_[:-1])
    step = dataset_steps(scenes, m.geometries_)[4]
    slow = old._scored(step.object, step.state, old._faces(step.object))
    for (_, _, _, f), (_, s) in zip(slow, old.scores(step.object, step.state), strict=True):
        assert np.ptp(f[..., :-1] @ m.weights_[:-1] - s) < 1e-9  # the corner term is gone, nothing else changed
    doc["features"] = doc["features"][:-1]
    with pytest.raises(ModelError, match="features"):
        LearnedPlacement.from_dict(doc)


def test_corner_distance_is_zero_in_a_corner_and_largest_in_the_middle() -> None:
    lay = layout(geometry("003 cracker box"), "+y", 0.0)
    assert lay is not None
    fx, _, _ = footprint(geometry("003 cracker box"), "+y", 0.0)
    assert lay.corner[0, 0] < 0.01 and lay.corner[-1, -1] < 0.01  # the window's ceil-rounded footprint: within a cell
    middle = lay.corner[len(lay.cx) // 2, len(lay.cz) // 2]
    assert middle == lay.corner.max() and middle > 0.05
    assert np.all(lay.corner >= lay.wall)
    i = len(lay.cx) // 2
    assert np.isclose(lay.corner[i, 0], BOX_WIDTH_M / 2 - abs(lay.cx[i]) - fx / 2)  # against an end wall: the side gap


def test_density_bandwidth_is_chosen_for_people_not_seen() -> None:
    """People put a type in one of two tight spots: the bandwidth that best predicts a left-out person is far
    narrower than Scott's rule (right for one Gaussian, which smears the two spots into one); with one person
    there is no one to leave out."""
    rng = np.random.default_rng(1)
    spots = np.array([[-0.1, -0.05], [0.1, 0.05]])
    points = spots[rng.integers(0, 2, 60)] + rng.normal(0, 0.003, (60, 2))
    people = np.repeat(np.arange(20), 3)
    chosen = _bandwidth(points, people, 0.05)
    assert chosen is not None
    scott = points.std(axis=0) * len(points) ** (-1 / 6)
    assert chosen[0] < 0.5 * scott[0] and chosen[1] < 0.5 * scott[1]
    assert _bandwidth(points, np.zeros(60, dtype=int), 0.05) is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("box_m"), r"^placement\.box_m: missing \(expected \[width, height, length\] in metres\)$"),
        (
            lambda d: d.update(height_model="tall"),
            r"^placement\.height_model: expected an object with intercept, "
            r"default, fill, surface \(sd optional\); got a string$",
        ),
        (
            lambda d: d.update(weights="heavy"),
            r"^placement\.weights: expected 12 numbers \(one per feature\); got a "
            r"string$",
        ),
        (
            lambda d: d["weights"].pop(),
            r"^placement\.weights: expected 12 numbers \(one per feature\); got a list of "
            r"11$",
        ),
        (lambda d: d["height_model"].pop("fill"), r"^placement\.height_model\.fill: missing \(expected a number\)$"),
        (
            lambda d: d["geometries"]["013 apple"].update(extents_m="big"),
            r"^placement\.geometries\.013 apple\.extents_m: expected 3 sizes in metres; got a string$",
        ),
        (
            lambda d: d["points"].update({"013 apple": [[0.1, "x"]]}),
            r"^placement\.points\.013 apple\[0\]\[1\]: expected an \[x, z\] point; got a string$",
        ),
        (lambda d: d["hyperparameters"].update(speed=3), r"^placement\.hyperparameters\.speed: unknown setting"),
        (
            lambda d: d["hyperparameters"].update(stride="2"),
            r"^placement\.hyperparameters\.stride: expected a whole number; got a string$",
        ),
        (
            lambda d: d["face_model"].update(mean_share=None),
            r"^placement\.face_model\.mean_share: expected a number; got null$",
        ),
        (
            lambda d: d.update(face_prior=[]),
            r"^placement\.face_prior: expected an object of face shares per object "
            r"type; got a list$",
        ),
    ],
)
def test_malformed_section_names_the_field_and_what_was_expected(fitted: dict, change, message: str) -> None:
    """Each wrong field is named with what belongs there, in words, not as Python's exception text."""
    doc = json.loads(json.dumps(fitted["learned"].to_dict()))
    assert len(doc["features"]) == 12
    change(doc)
    with pytest.raises(ModelError, match=message) as info:
        LearnedPlacement.from_dict(doc)
    assert "Error" not in str(info.value)
    with pytest.raises(ModelError, match=r"^placement: expected an object \(the placement section\); got a string$"):
        LearnedPlacement.from_dict("placement")  # type: ignore[arg-type]


def test_malformed_section_in_a_model_file_is_one_line_naming_the_field(
    fitted: dict, scenes: list, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from packseq.modelfile import model_to_dict, save_model
    from packseq.training import train_model

    model = train_model([s.order for s in scenes], families=[])
    model.placement = fitted["learned"]
    doc = json.loads(save_model(model, tmp_path / "m.json").read_text())
    assert "placement" in model_to_dict(model)
    del doc["placement"]["box_m"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["plan", "013 apple", "--model", str(bad)]) != 0
    err = capsys.readouterr().err.strip()
    assert "placement.box_m: missing (expected [width, height, length] in metres)" in err
    assert "KeyError" not in err and len(err.splitlines()) == 1
