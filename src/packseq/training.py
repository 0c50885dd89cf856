"""Train a model: the chain and every order-model family, fitted on the same sequences, with provenance."""

from __future__ import annotations

import datetime as _dt
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from packseq import __version__
from packseq.errors import ModelError, PackseqError
from packseq.markov.chain import MarkovChain
from packseq.markov.mining import DEFAULT_MIN_SUPPORT, Encoded, SupportTable, count_support
from packseq.model import Model, names_mode
from packseq.models.base import OrderModel
from packseq.planning.options import CHAIN_METHOD_NAMES
from packseq.sequences import SequenceSource, content_hash

__all__ = ["FAMILY_MAX_OBJECTS", "model_from_counts", "train_model"]

FAMILY_MAX_OBJECTS = 1000
"""Most objects the families are trained over by default: their fits grow with objects x choice steps (and
precedence's table with objects squared), so past this ``train`` skips them with a warning naming the option
that raises it (``--family-max-objects``); the chain has no such limit (docs/scale.md)."""


def train_model(
    sequences: Sequence[Sequence[str]] | SequenceSource | Encoded,
    *,
    min_support: float = DEFAULT_MIN_SUPPORT,
    self_loops: bool = True,
    min_direction_ratio: float | None = None,
    selection: Mapping[str, Any] | None = None,
    source: str | SequenceSource = "sequences",
    families: Sequence[str] | None = None,
    family_max_objects: int | None = FAMILY_MAX_OBJECTS,
    **family_options: Any,
) -> Model:
    """Fit the chain and the families (all registered ones, or those named in ``families``).

    ``min_direction_ratio`` adds the author's direction filter to the chain (:meth:`MarkovChain.fit`);
    ``selection`` (which events and participants a BoxED folder contributed) is recorded in the provenance.
    ``min_direction_ratio`` adds the author's direction filter to the chain (:meth:`MarkovChain.fit`);
    ``selection`` (which events and participants a BoxED folder gave) is recorded in the provenance.
    ``family_options`` (e.g. ``attributes=path``) go to every family's ``fit``. A family that refuses to fit
    (raises a :class:`PackseqError`) is left out with a warning, and the reason is recorded under
    ``provenance["families_skipped"]``.
    """
    from packseq import models

    if isinstance(sequences, SequenceSource):
        source = sequences
    elif isinstance(sequences, Encoded):
        source = SequenceSource(None, str(source), "sequences", encoded=sequences)
    else:
        source = SequenceSource([tuple(s) for s in sequences], str(getattr(source, "name", source)), "sequences")
    table = count_support(source.encoded)
    kinds = models.available() if families is None else list(families)
    seqs = [s for s in source.sequences if s] if kinds else []
    return model_from_counts(
        table,
        seqs,
        source_name=source.name,
        source_kind=source.kind,
        content_hash=content_hash(source),
        min_support=min_support,
        self_loops=self_loops,
        min_direction_ratio=min_direction_ratio,
        selection=selection,
        families=families,
        family_max_objects=family_max_objects,
        **family_options,
    )


def model_from_counts(
    table: SupportTable,
    family_sequences: Sequence[Sequence[str]],
    *,
    source_name: str,
    source_kind: str,
    content_hash: str,
    min_support: float = DEFAULT_MIN_SUPPORT,
    self_loops: bool = True,
    min_direction_ratio: float | None = None,
    selection: Mapping[str, Any] | None = None,
    families: Sequence[str] | None = None,
    provenance: Mapping[str, Any] | None = None,
    family_max_objects: int | None = FAMILY_MAX_OBJECTS,
    **family_options: Any,
) -> Model:
    """The model of counted data: every engine's counts (:mod:`packseq.engines`) become a model here.

    ``family_sequences`` are the non-empty sequences the families fit on (all of them in memory, a bounded
    sample for an engine); ``provenance`` adds entries (e.g. that sample's size) to the recorded ones.
    With more than ``family_max_objects`` objects (None: no limit) the families are skipped with one warning,
    or, when they were asked for by name, refused.
    """
    from packseq import models

    if not table.n_sequences:
        raise ModelError(f"cannot train on {source_name!r}: it holds no non-empty sequence")
    chain = MarkovChain.fit(
        table, min_support=min_support, self_loops=self_loops, min_direction_ratio=min_direction_ratio
    )
    kinds = models.available() if families is None else list(families)
    seqs = family_sequences if kinds else []
    fitted: dict[str, OrderModel] = {}
    skipped: dict[str, str] = {}
    if kinds and family_max_objects is not None and len(table.items) > family_max_objects:
        reason = (
            f"{len(table.items)} objects is more than the families' limit of {family_max_objects} "
            "(--family-max-objects N raises it; their fits grow with the number of objects)"
        )
        if families is not None:
            raise ModelError(f"cannot train families {', '.join(kinds)}: {reason}")
        warnings.warn(f"model families not trained: {reason}", stacklevel=3)
        skipped = dict.fromkeys(kinds, reason)
        kinds = []
    for k in kinds:
        if k in CHAIN_METHOD_NAMES:
            raise ModelError(f"family kind {k!r} clashes with a chain method ({', '.join(CHAIN_METHOD_NAMES)})")
        try:
            fitted[k] = models.get(k).fit(seqs, **family_options)
        except PackseqError as exc:
            if families is not None:
                raise
            skipped[k] = str(exc)
            warnings.warn(f"model family {k!r} not trained: {exc}", stacklevel=3)
    vocabulary = chain.vocabulary
    record: dict[str, Any] = {
        "source": source_name,
        "source_kind": source_kind,
        "sequences": table.n_sequences,
        "content_hash": content_hash,
        "packseq_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
        **(provenance or {}),
    }
    if skipped:
        record["families_skipped"] = skipped
    if selection:
        record["selection"] = dict(selection)
    options: dict[str, Any] = {"min_support": min_support, "self_loops": self_loops}
    if min_direction_ratio is not None:
        options["min_direction_ratio"] = min_direction_ratio
    options.update(_jsonable_options(family_options))
    return Model(chain, fitted, record, vocabulary, options, names_mode(vocabulary, source_kind))


def _jsonable_options(options: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in options.items()}
