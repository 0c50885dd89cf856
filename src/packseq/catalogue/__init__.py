"""The 24 BoxED objects (names, aliases, resolution with suggestions) and their attribute file.

:mod:`packseq.catalogue.objects` holds the objects; :mod:`packseq.catalogue.attributes` reads the
object-attribute file (mass, size, fragility, shape, with sources).
"""

from packseq.catalogue.objects import *  # noqa: F403
from packseq.catalogue.objects import __all__ as _objects_all

__all__ = list(_objects_all)
