"""A 6-DoF pose: a 3x3 rotation and a translation, both read-only numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Pose"]


@dataclass(frozen=True, slots=True, eq=False)
class Pose:
    """One pose as BoxED stores it (rows of the rotation matrix as written in the file)."""

    rotation: np.ndarray
    """3x3 rotation matrix."""
    translation: np.ndarray
    """Translation, 3 numbers (metres, or the box-normalised frame for place poses)."""

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Pose):
            return NotImplemented
        return bool(
            np.array_equal(self.rotation, other.rotation) and np.array_equal(self.translation, other.translation)
        )

    def __hash__(self) -> int:
        return hash((self.rotation.tobytes(), self.translation.tobytes()))

    def __repr__(self) -> str:
        t = ", ".join(f"{v:.3f}" for v in self.translation)
        return f"Pose(translation=({t}))"

    @property
    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.translation
        return out

    def orthonormality_error(self) -> float:
        """Largest deviation of ``R Rᵀ`` from the identity (0 for a perfect rotation)."""
        r = self.rotation
        return float(np.abs(r @ r.T - np.eye(3)).max())
