"""The names a scenario may refer to on its robot: what semantic validation reads.

Semantic validation needs joint, frame and body names, the merged position
limits (URDF, then the built-in profile) and whether a body's contact points
can be taken from its collision geometry — not the dynamics. The language only
holds this value; :func:`lqpscen.model.names.robot_names` loads it from a URDF.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lqpscen.errors import ModelError


@dataclass(frozen=True)
class RobotNames:
    """Names on a robot model.

    ``joints``: actuated joints in model order; ``frames``: every Pinocchio frame
    (links, joints, sensor frames); ``bodies``: links; ``limits``: joint → (lower,
    upper) position limits of the model and its built-in profile (rad); ``robot``:
    what else validation reads of the model — its ``profile``, ``srdf`` and
    ``contact_points(body)`` (``lqpscen.model.names_cache.CachedModel``, which
    answers from the on-disk cache without building the model when it can)."""

    urdf: str
    joints: tuple[str, ...]
    frames: frozenset[str]
    bodies: frozenset[str]
    limits: dict[str, tuple[float, float]]
    robot: Any

    def contact_problem(self, body: str) -> str | None:
        """Why ``body``'s contact points cannot come from its collision geometry, or None."""
        try:
            self.robot.contact_points(body)
        except ModelError as exc:
            return str(exc)
        return None
