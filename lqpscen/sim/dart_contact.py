"""DART's contact-constraint parameters that dartpy does not bind.

DART's ``ContactConstraint`` (a rigid, velocity-level contact: the normal impulse
``λ ≥ 0`` makes the normal relative velocity ``v_n ≥ v_b``) corrects penetration
through the "bouncing" target velocity ::

    v_b = min(ERP · max(d − d_a, 0) / Δt, v_max)          [m/s]

with ``d`` the contact's penetration depth (m), ``d_a`` the error allowance (m, DART
default 0), ``ERP`` the error-reduction parameter (1/step, DART default 0.01), ``v_max``
the largest correction velocity (m/s, 0.1) and ``Δt`` the simulation step (s); ``CFM``
(default 1e-5) regularises the LCP's diagonal. These are class-level (process-wide) members; dartpy
6.20 binds them for the joint constraints only, so this module calls DART's own static
setters and getters, exported by the dartpy extension, through :mod:`ctypes`, and
checks each value by reading it back.

Why the allowance matters: DART's default ``d_a = 0`` drives every resting contact's
depth to zero, and a collision detector reports only pairs that touch or penetrate
(ODE's box–box with depth ≥ 0). A sole corner resting at a depth of 0–1 µm leaves the
contact set at the first rounding below zero; for that one step nothing holds it, the
ankle torque tips the foot, the corner comes back ~0.15 mm deep and the next impulse
stops it — a one-step dip of the measured foot force and a joint-velocity reversal
(measured in ``docs/simulation.md``). With ``d_a > 0`` resting contacts keep a depth
between 0 and ``d_a`` that is not corrected, so they stay in the contact set (the
"contact surface layer" of ODE-based simulators).

Why the allowance alone is not enough, and the constraint-force mixing: the contact
holds each corner's normal velocity at zero at the positions the contacts were found at,
``J_n(q_k) v_{k+1} = 0``, and the positions are then integrated, ``q_{k+1} = q_k ⊕ Δt
v_{k+1}``, so a corner moves by the second-order term ``½ Δt² (J̇ v)·n`` per step. Under
a stance foot whose leg moves over it that term points out of the ground (measured
0.05–0.18 µm per 1 ms step, with the foot's yaw, in ``docs/simulation.md``): nothing
in the contact pushes back in, a corner's depth falls to zero in tens of milliseconds,
and it drops out as above. With ``CFM = ε`` the normal row's velocity is
``v_n = −ε (J M⁻¹ Jᵀ)_nn λ_n`` instead of 0, a sinking in proportion to the corner's
impulse; with ``ε`` large enough the load presses a resting corner into the allowance
layer faster than the integration lifts it, and it settles where the position correction
above ``d_a`` balances the sinking.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Final

from lqpscen.errors import SimulationError

_PREFIX: Final = "_ZN4dart10constraint17ContactConstraint"
# parameter → (mangled setter, mangled getter). The largest correction velocity is left
# out: setting it also marks it "user configured" in DART, which reset cannot undo.
_SYMBOLS: Final[dict[str, tuple[str, str]]] = {
    "error_allowance": ("17setErrorAllowanceEd", "17getErrorAllowanceEv"),
    "error_reduction": ("26setErrorReductionParameterEd", "26getErrorReductionParameterEv"),
    "constraint_force_mixing": ("24setConstraintForceMixingEd", "24getConstraintForceMixingEv"),
}
PARAMETERS: Final = tuple(_SYMBOLS)


class DartContactParameterError(SimulationError):
    """A DART contact parameter could not be set (unknown name, or the symbol is not
    exported by this dartpy build)."""


_functions: dict[str, tuple[Callable[[float], None], Callable[[], float]]] = {}
#: each parameter's value when this module first touched it: DART's default
_defaults: dict[str, float] = {}


def _lookup(name: str) -> tuple[Callable[[float], None], Callable[[], float]]:
    if name not in _SYMBOLS:
        raise DartContactParameterError(
            f"unknown DART contact parameter {name!r}; valid: {', '.join(PARAMETERS)}"
        )
    if name not in _functions:
        import dartpy  # the extension that holds DART's symbols

        lib = ctypes.CDLL(dartpy.__file__)
        setter_sym, getter_sym = _SYMBOLS[name]
        try:
            setter = getattr(lib, _PREFIX + setter_sym)
            getter = getattr(lib, _PREFIX + getter_sym)
        except AttributeError as exc:
            raise DartContactParameterError(
                f"this dartpy build does not export ContactConstraint's {name} ({exc})"
            ) from exc
        setter.argtypes, setter.restype = [ctypes.c_double], None
        getter.argtypes, getter.restype = [], ctypes.c_double
        _functions[name] = (setter, getter)
        _defaults[name] = float(getter())
    return _functions[name]


def get_parameter(name: str) -> float:
    """The current (process-wide) value of one of :data:`PARAMETERS`."""
    return float(_lookup(name)[1]())


def set_parameter(name: str, value: float) -> None:
    """Set one of :data:`PARAMETERS` for every DART world of this process; the value is
    read back and must be the one set."""
    setter, getter = _lookup(name)
    setter(float(value))
    if getter() != float(value):
        raise DartContactParameterError(
            f"DART's ContactConstraint {name} reads back {getter()} after setting {value}"
        )


def reset() -> None:
    """Every parameter this module has set back to its value before (DART's default)."""
    for name, default in _defaults.items():
        set_parameter(name, default)
