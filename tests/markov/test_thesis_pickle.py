"""The legacy (thesis) pickle importer: exact levels, numpy scalars, and refusal of anything that runs code."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest

from packseq.catalogue import CATALOGUE, START
from packseq.errors import ModelError
from packseq.markov.chain import MarkovChain
from packseq.markov.decoding import beam_search
from packseq.markov.thesis_pickle import dumps_tables, safe_loads
from packseq.modelfile import import_legacy, load_model, save_model

STATES = [START, *CATALOGUE.keys]


def _tables(n: int = len(STATES)) -> list:
    """Hand-made tables that no breadth-first search would produce (order not by probability, a state on
    two levels), with numpy scalars; every other state has no levels."""
    tables: list = [[] for _ in range(n)]
    tables[0] = [
        [(np.int64(2), np.float64(0.25)), (np.int64(17), np.float64(0.75))],  # cracker box listed first
        [(np.int32(5), np.float32(0.5)), (np.int64(2), np.float64(0.1))],  # cracker box again, deeper
    ]
    tables[2] = [[(np.int64(5), 1.0)]]
    tables[17] = [[(6, 0.5), (4, 0.5)]]
    return tables


def _write(tmp_path, obj, protocol=4, name="model.pkl"):
    path = tmp_path / name
    path.write_bytes(pickle.dumps(obj, protocol=protocol))
    return path


@pytest.mark.parametrize("protocol", [0, 2, 4, 5])
def test_levels_are_kept_exactly_as_given(tmp_path, protocol):
    model = import_legacy(_write(tmp_path, _tables(), protocol))
    chain = model.chain
    assert chain.has_explicit_levels
    assert chain.states == tuple(STATES)
    assert chain.levels(START) == [
        [(STATES[2], 0.25), (STATES[17], 0.75)],
        [(STATES[5], 0.5), (STATES[2], pytest.approx(0.1))],
    ]
    assert chain.levels(STATES[2]) == [[(STATES[5], 1.0)]]
    assert chain.levels(STATES[3]) == []
    # transitions are the first levels
    assert chain.probability(START, STATES[17]) == 0.75
    assert chain.successors(START) == {STATES[17]: 0.75, STATES[2]: 0.25}
    assert model.names == "catalogue"
    assert model.provenance["source_kind"] == "legacy-pickle"
    assert model.provenance["content_hash"].startswith("sha256:")


def test_imported_levels_drive_the_decoder_in_their_own_order(tmp_path):
    model = import_legacy(_write(tmp_path, _tables()))
    # level 1 of <start> lists the cracker box (0.25) before the bleach cleanser (0.75): beam-1 still takes
    # the more probable one; the tomato soup can is reached at level 2 of <start> only
    assert beam_search(model.chain, [STATES[2], STATES[17]], beam_width=1, max_length=1) == [STATES[17]]
    assert beam_search(model.chain, [STATES[5]], max_length=None) == [STATES[5]]


def test_a_chain_exported_to_the_legacy_format_comes_back_identical(tmp_path):
    shipped = load_model(None).chain
    path = tmp_path / "thesis.pkl"
    path.write_bytes(dumps_tables(shipped))
    imported = import_legacy(path).chain
    for state in STATES:
        assert imported.levels(state) == shipped.levels(state)
    objects = list(CATALOGUE.keys[:12])
    assert beam_search(imported, objects, max_length=3) == beam_search(shipped, objects, max_length=3)


def test_import_survives_a_model_file_round_trip(tmp_path):
    model = import_legacy(_write(tmp_path, _tables()))
    again = load_model(save_model(model, tmp_path / "m.json"))
    for state in STATES:
        assert again.chain.levels(state) == model.chain.levels(state)


def test_python2_style_numpy_module_path_is_accepted(tmp_path):
    data = pickle.dumps(_tables(), protocol=0)
    data = data.replace(b"numpy._core.multiarray", b"numpy.core.multiarray")
    assert b"numpy.core.multiarray" in data
    path = tmp_path / "py2.pkl"
    path.write_bytes(data)
    assert import_legacy(path).chain.levels(STATES[2]) == [[(STATES[5], 1.0)]]


class _Shell:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


class _Eval:
    def __reduce__(self):
        return (eval, ("__import__('os').getcwd()",))


@pytest.mark.parametrize("make", ["os.system", "eval", "class", "object dtype", "structured dtype"])
def test_hostile_pickles_are_refused_before_anything_runs(tmp_path, make):
    marker = tmp_path / "pwned"
    payload = {
        "os.system": lambda: [_Shell(marker)],
        "eval": lambda: [_Eval()],
        "class": lambda: [MarkovChain],
        "object dtype": lambda: [np.array([None], dtype=object)[0:1].dtype],
        "structured dtype": lambda: [np.dtype([("a", "f8"), ("b", "i4")])],
    }[make]()
    path = _write(tmp_path, payload)
    with pytest.raises(ModelError, match=r"refusing") as info:
        import_legacy(path)
    assert str(path) in str(info.value)
    assert not marker.exists()


def test_object_dtype_scalar_is_refused():
    # the scalar constructor with an object dtype would build arbitrary objects from raw bytes
    data = pickle.dumps(np.array([1.5])[0], protocol=2).replace(b"f8", b"O8")
    with pytest.raises(ModelError, match="refusing"):
        safe_loads(data)


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        ({"not": "a list"}, "expected a list with one entry per state"),
        ([[]] * 24, "expected 25 states"),
        ([[[(0, 0.5)]]] + [[]] * 24, r"state 0 level 1 entry 0: state index must be an integer in 1\.\.24"),
        ([[[(1, 1.5)]]] + [[]] * 24, r"probability must be a number in \[0, 1\]"),
        ([[[(1, "0.5")]]] + [[]] * 24, r"probability must be a number"),
        ([[[(1,)]]] + [[]] * 24, "expected an .index, probability. pair"),
        ([[[(1, 0.7), (2, 0.7)]]] + [[]] * 24, r"level 1: probabilities sum to 1\.4"),
        ([[[(1, 0.5), (1, 0.5)]]] + [[]] * 24, "listed twice"),
    ],
)
def test_wrong_shapes_are_explained(tmp_path, obj, message):
    with pytest.raises(ModelError, match=message):
        import_legacy(_write(tmp_path, obj))


def test_unreadable_files(tmp_path):
    bad = tmp_path / "cut.pkl"
    bad.write_bytes(pickle.dumps(_tables())[:40])
    with pytest.raises(ModelError, match="not a readable pickle"):
        import_legacy(bad)
    with pytest.raises(ModelError, match="no such file"):
        import_legacy(tmp_path / "absent.pkl")


def test_codecs_encode_is_only_latin1_text():
    assert safe_loads(b"c_codecs\nencode\n(Vab\nVlatin1\ntR.") == b"ab"
    with pytest.raises(ModelError, match=r"refusing _codecs\.encode"):
        safe_loads(b"c_codecs\nencode\n(Vab\nVrot13\ntR.")


def test_a_deeply_nested_pickle_is_refused_in_one_line(tmp_path):
    # a pickle of 100,000 nested lists, built from opcodes (EMPTY_LIST, then APPEND into the outer one)
    body = b"\x80\x04" + b"]" * 100_000 + b"a" * 99_999 + b"."
    path = tmp_path / "deep.pkl"
    path.write_bytes(body)
    with pytest.raises(ModelError) as info:
        import_legacy(path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 300


def test_a_huge_probability_is_refused_without_overflow(tmp_path):
    tables = _tables()
    tables[2] = [[(5, 2**2000)]]
    with pytest.raises(ModelError, match=r"probability must be a number in \[0, 1\]"):
        import_legacy(_write(tmp_path, tables))


def _memo_bomb(depth: int = 30, width: int = 8) -> bytes:
    """A few hundred bytes whose memo references expand to width**depth lists: one list referenced ``width`` times
    per level (pickle writes each shared list once, then a memo GET per further reference)."""
    inner: list = [1.0]
    for _ in range(depth):
        inner = [inner] * width
    tables: list = [[] for _ in STATES]
    tables[2] = [[(5, 0.5), inner]]  # a malformed entry: quoting it in full would never finish
    return pickle.dumps(tables, protocol=4)


def test_a_memo_bomb_is_refused_quickly_with_a_short_message(tmp_path):
    data = _memo_bomb()
    assert len(data) < 50_000
    path = tmp_path / "bomb.pkl"
    path.write_bytes(data)
    with pytest.raises(ModelError, match="nests containers more than 6 deep") as info:
        import_legacy(path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 300


def test_a_shallow_but_wide_expansion_is_refused_by_the_object_count(tmp_path):
    row = [(5, 0.5)] * 2_000  # 2,000 references to one pair per level, 1,000 levels: 6 million objects
    tables: list = [[] for _ in STATES]
    tables[2] = [row] * 1_000
    path = _write(tmp_path, tables)
    assert path.stat().st_size < 100_000
    with pytest.raises(ModelError, match="more than 1,000,000 objects"):
        import_legacy(path)


def test_a_malformed_deep_entry_is_quoted_briefly():
    inner: list = [0.5]
    for _ in range(25):
        inner = [inner] * 8
    tables: list = [[] for _ in STATES]
    tables[2] = [[inner]]
    from packseq.markov.thesis_pickle import parse_tables

    with pytest.raises(ModelError, match=r"expected an \(index, probability\) pair") as info:
        parse_tables(tables, n_states=len(STATES))
    assert len(str(info.value)) < 200


def test_an_oversized_or_special_file_is_refused(tmp_path):
    from packseq.markov import thesis_pickle

    big = tmp_path / "big.pkl"
    with big.open("wb") as f:
        f.truncate(thesis_pickle.MAX_PICKLE_BYTES + 1)
    with pytest.raises(ModelError, match="more than the"):
        import_legacy(big)
    fifo = tmp_path / "fifo.pkl"
    os.mkfifo(fifo)
    with pytest.raises(ModelError, match="not a regular file"):
        import_legacy(fifo)
