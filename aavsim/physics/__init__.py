"""The MuJoCo fidelity: arena, water forces, low-level control and the :class:`MujocoTruth`.

``MujocoTruth`` is imported lazily so that ``import aavsim.physics`` stays cheap and works while
parts of the package (the arena) are still being built.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from aavsim.physics.mujoco_truth import MujocoTruth

__all__ = ["MujocoTruth"]


def __getattr__(name: str) -> Any:
    if name == "MujocoTruth":
        from aavsim.physics.mujoco_truth import MujocoTruth

        return MujocoTruth
    raise AttributeError(f"module 'aavsim.physics' has no attribute {name!r}")
