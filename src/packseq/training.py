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
from packseq.markov.mining import DEFAULT_MIN_SUPPORT, Encoded, count_support
from packseq.model import Model, names_mode
from packseq.models.base import OrderModel
from packseq.planning.options import CHAIN_METHOD_NAMES
from packseq.sequences import SequenceSource, content_hash

__all__ = ["train_model"]


def train_model(
    sequences: Sequence[Sequence[str]] | SequenceSource | Encoded,
    *,
    min_support: float = DEFAULT_MIN_SUPPORT,
    self_loops: bool = True,
    min_direction_ratio: float | None = None,
    selection: Mapping[str, Any] | None = None,
    source: str | SequenceSource = "sequences",
    families: Sequence[str] | None = None,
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
    if not table.n_sequences:
        raise ModelError(f"cannot train on {source.name!r}: it holds no non-empty sequence")
    chain = MarkovChain.fit(
        table, min_support=min_support, self_loops=self_loops, min_direction_ratio=min_direction_ratio
    )
    kinds = models.available() if families is None else list(families)
    seqs = [s for s in source.sequences if s] if kinds else []
    fitted: dict[str, OrderModel] = {}
    skipped: dict[str, str] = {}
    for k in kinds:
        if k in CHAIN_METHOD_NAMES:
            raise ModelError(f"family kind {k!r} clashes with a chain method ({', '.join(CHAIN_METHOD_NAMES)})")
        try:
            fitted[k] = models.get(k).fit(seqs, **family_options)
        except PackseqError as exc:
            if families is not None:
                raise
            skipped[k] = str(exc)
            warnings.warn(f"model family {k!r} not trained: {exc}", stacklevel=2)
    vocabulary = chain.vocabulary
    kind = source.kind
    provenance: dict[str, Any] = {
        "source": source.name,
        "source_kind": kind,
        "sequences": table.n_sequences,
        "content_hash": content_hash(source),
        "packseq_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    if skipped:
        provenance["families_skipped"] = skipped
    if selection:
        provenance["selection"] = dict(selection)
    options: dict[str, Any] = {"min_support": min_support, "self_loops": self_loops}
    if min_direction_ratio is not None:
        options["min_direction_ratio"] = min_direction_ratio
    options.update(_jsonable_options(family_options))
    return Model(chain, fitted, provenance, vocabulary, options, names_mode(vocabulary, kind))


def _jsonable_options(options: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in options.items()}
