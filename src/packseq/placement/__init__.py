"""Where each object goes: placement suggestions learned from the BoxED demonstrations (docs/placements.md)."""

from packseq.placement.base import PlacementMethod, Suggestion
from packseq.placement.baselines import CentreBaseline, LowestSpotBaseline, TypeMeanBaseline
from packseq.placement.learned import LearnedPlacement, fit_all

__all__ = [
    "CentreBaseline",
    "LearnedPlacement",
    "LowestSpotBaseline",
    "PlacementMethod",
    "Suggestion",
    "TypeMeanBaseline",
    "fit_all",
]
