"""Model error: the simulated robot made different from the controller's model.

The controller's Pinocchio model is the URDF's; the DART robot loaded from the same
URDF is changed here, after loading, and nothing of it reaches the controller
(``[simulation.model_error]``, :mod:`lqpscen.spec.realism`):

- ``mass_scale`` s: every body's mass m and rotational inertia I (about its CoM) × s;
- a payload Δm and a CoM offset δ (body frame, m) per body: mass ``m' = s m + Δm``,
  local CoM ``c' = c + δ``, inertia about the CoM ``I' = (m'/m) I`` (a uniformly denser
  body — the payload is spread over the body, not a point mass);
- joint viscous friction b (N·m·s/rad, DART's joint damping, ``τ = −b q̇``) and Coulomb
  friction τ_c (N·m, DART's friction constraint: the joint sticks while the torque it
  needs stays below τ_c, else slides against ``−τ_c sign(q̇)``).

The true ground friction and the objects' true masses and frictions are set where the
simulator makes the ground and the objects (``SimSettings.ground_friction``,
``WorldObject``); DART combines two surfaces' coefficients by taking the smaller.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import dartpy as dart
import numpy as np

from lqpscen.errors import SimulationError, unknown_name


@dataclass(frozen=True)
class PayloadError:
    """A body's added mass (kg) and CoM offset (m, body frame)."""

    added_mass: float = 0.0
    com_offset: tuple[float, ...] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class JointTerms:
    """A joint's viscous (N·m·s/rad) and Coulomb (N·m) friction."""

    viscous: float = 0.0
    coulomb: float = 0.0


@dataclass(frozen=True)
class ModelErrorSettings:
    """The simulated robot's differences from its model (module docstring)."""

    mass_scale: float = 1.0
    bodies: Mapping[str, PayloadError] = field(default_factory=dict)
    joints: Mapping[str, JointTerms] = field(default_factory=dict)

    @property
    def is_empty(self) -> bool:
        return self.mass_scale == 1.0 and not self.bodies and not self.joints


def apply_model_error(skeleton: Any, settings: ModelErrorSettings) -> None:
    """Change the DART robot ``skeleton`` (a ``dartpy.dynamics.Skeleton``) in place."""
    if settings.is_empty:
        return
    bodies = {skeleton.getBodyNode(i).getName(): i for i in range(skeleton.getNumBodyNodes())}
    for name in settings.bodies:
        if name not in bodies:
            raise SimulationError(unknown_name("simulated robot body", name, bodies))
    s = settings.mass_scale
    for name, i in bodies.items():
        err = settings.bodies.get(name)
        if s == 1.0 and err is None:
            continue
        body = skeleton.getBodyNode(i)
        inertia = body.getInertia()
        m = float(inertia.getMass())
        new_m = s * m + (err.added_mass if err is not None else 0.0)
        com = np.asarray(inertia.getLocalCOM(), dtype=np.float64)
        if err is not None:
            com = com + np.asarray(err.com_offset, dtype=np.float64)
        moment = np.asarray(inertia.getMoment(), dtype=np.float64) * (new_m / m)
        body.setInertia(dart.dynamics.Inertia(new_m, com, moment))
    dofs = {skeleton.getDof(i).getName(): i for i in range(skeleton.getNumDofs())}
    for name, terms in settings.joints.items():
        if name not in dofs:
            raise SimulationError(unknown_name("simulated robot joint", name, dofs))
        dof = skeleton.getDof(dofs[name])
        dof.setDampingCoefficient(float(terms.viscous))
        dof.setCoulombFriction(float(terms.coulomb))
