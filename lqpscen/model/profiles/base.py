"""A robot profile: what lqpscen knows about a robot beyond its URDF.

A profile is data: where its URDF (and SRDF) are installed, realistic limits where
the URDF has placeholders, and its feet — the body whose collision geometry touches
the ground, the sole rectangle of its contact points when that geometry is a mesh
(or to override it), the sole frame the walk steers. ``docs/robots.md`` says how to
add one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from lqpscen.errors import ModelError
from lqpscen.model.geometry import Sole
from lqpscen.model.limits import LimitOverride
from lqpscen.model.srdf import Srdf, read_srdf

Side = Literal["left", "right"]


@dataclass(frozen=True)
class FootProfile:
    """One foot: ``body`` (the URDF link a foot contact is on) and ``frame`` (the sole
    frame the walk's swing task and footstep plan use)."""

    body: str
    frame: str


@dataclass(frozen=True)
class RobotProfile:
    """A built-in robot (``robot.model = name``).

    - ``urdf`` / ``srdf``: functions returning the installed files (the SRDF may be
      absent); they raise ModelError naming what to install when it is missing;
    - ``limits``: overrides of the URDF's limits (v_max rad/s, tau_max N·m, q rad),
      applied below the scenario's ``robot.limits``;
    - ``feet``: ``left`` / ``right`` foot (contact body, walk frame);
    - ``soles``: body → contact rectangle, used instead of the body's collision
      geometry when a contact on it lists neither ``points`` nor ``sole``;
    - ``position_gains``: joint → (kp N·m/rad, kd N·m·s/rad) of the robot's joint
      position servos, used by ``actuation.mode = "position"`` where the scenario gives
      none (empty: the scenario must give them);
    - ``summary``: one line for the schema and the docs.
    """

    name: str
    summary: str
    urdf: Callable[[], Path]
    srdf: Callable[[], Path] | None = None
    limits: Mapping[str, LimitOverride] = field(default_factory=dict)
    feet: Mapping[Side, FootProfile] = field(default_factory=dict)
    soles: Mapping[str, Sole] = field(default_factory=dict)
    position_gains: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """How error messages name the profile's limits."""
        return f"built-in '{self.name}' profile"

    def read_srdf(self) -> Srdf | None:
        """The profile's SRDF, parsed, or None when it has none."""
        return None if self.srdf is None else read_srdf(self.srdf())


def installed_file(distribution: str, relative: str) -> Path:
    """A file of an installed robot-description distribution, under its
    ``<prefix>/share``; raises ModelError naming the distribution to install."""
    from lqpscen.model.packages import installed_share_dirs

    for dist, share in installed_share_dirs():
        if dist == distribution and (share / relative).is_file():
            return share / relative
    raise ModelError(
        f"'{relative}' not found: the Python distribution '{distribution}' is not installed "
        f"(pip install {distribution}) or does not ship it"
    )
