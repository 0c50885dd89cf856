"""Data files shipped inside packseq: ``default_model.json``, the model ``load_model(None)`` returns.

Regenerate it from the repository root with::

    packseq train ../shared/boxed/Dataset -o src/packseq/resources/default_model.json
"""

__all__ = []
