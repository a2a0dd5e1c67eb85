"""The physical failure checks of a run: the robot fell, or a kept contact carries nothing.

- **fall**: a floating base lower than a threshold above the ground
  (:func:`fall_threshold`: :attr:`RunOptions.fall_height`, else the scenario's
  ``simulation.fall_height``, else :data:`FALL_FRACTION` of the base's height at t = 0,
  so that a tall robot's fall is seen as early as a small one's);
- **contact lost**: a contact the step command says must carry load
  (:attr:`lqpscen.tasks.ContactCommand.carries_load`: active, not being released,
  at its nominal force weight) on whose body the simulator measures less than
  :attr:`RunOptions.contact_lost_force` for :attr:`RunOptions.contact_lost_time` —
  the robot tipped over an edge of its support or fell.

And one explanation: a contact that **slides** while it carries load — its points,
which eq. 5 holds still, moved more than :data:`SLIP_DISTANCE` over the last
:data:`SLIP_WINDOW` — is named when the run then fails (a QP that cannot be solved
is the usual consequence), with the friction the controller assumed and the
ground's: a controller that believes in more friction than the surface offers asks
for forces the surface cannot give.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from lqpscen.control.result import Failure, RunOptions
from lqpscen.model import State
from lqpscen.tasks import ContactCommand

#: Without a threshold given, a floating base lower than this fraction of its initial
#: height above the ground has fallen (the iCub's base starts at 0.61 m, TALOS's at 1.02 m).
FALL_FRACTION = 0.5
#: The threshold (m) when neither a height nor the initial state is known.
DEFAULT_FALL_HEIGHT = 0.25

#: A contact whose points move more than this (m, horizontally) ...
SLIP_DISTANCE = 0.005
#: ... within this time (s) while it carries load is sliding.
SLIP_WINDOW = 0.5


def fall_threshold(
    options: RunOptions, scenario_height: float | None, initial_height: float | None
) -> float:
    """The base height (m above the ground) below which the robot has fallen: the run's
    option, else the scenario's ``simulation.fall_height``, else :data:`FALL_FRACTION` of
    ``initial_height`` (the base's height above the ground at t = 0), else
    :data:`DEFAULT_FALL_HEIGHT`."""
    if options.fall_height is not None:
        return options.fall_height
    if scenario_height is not None:
        return scenario_height
    if initial_height is not None and initial_height > 0:
        return FALL_FRACTION * initial_height
    return DEFAULT_FALL_HEIGHT


class FailureChecks:
    """Watches a run for a fall or a lost contact (one instance per run)."""

    def __init__(
        self,
        options: RunOptions,
        *,
        floating_base: bool,
        ground_height: float,
        bodies: Mapping[str, str],
        frictions: Mapping[str, float] | None = None,
        ground_friction: float | None = None,
        fall_height: float | None = None,
    ) -> None:
        self.options = options
        #: the base height (m above the ground) below which the robot has fallen
        self.fall_height = (
            fall_height if fall_height is not None else fall_threshold(options, None, None)
        )
        self.floating_base = floating_base
        self.ground = ground_height
        #: contact name → the URDF body it is on
        self.bodies = dict(bodies)
        #: contact name → the friction coefficient μ the controller assumes (eq. 6)
        self.frictions = dict(frictions or {})
        self.ground_friction = ground_friction
        self._lost_since: dict[str, float] = {}
        #: contact name → (time, its points (k, 3)) while it carries load
        self._track: dict[str, deque[tuple[float, NDArray[np.float64]]]] = {}

    def check(
        self,
        t: float,
        state: State,
        contacts: Mapping[str, ContactCommand],
        contact_fz: Mapping[str, float],
    ) -> Failure | None:
        """The failure at ``t``, if any: ``contacts`` the step's contact commands,
        ``contact_fz`` the normal force the simulator measures on each contact (N)."""
        opts = self.options
        # a fixed base cannot fall (and its q has no base coordinates)
        height = float(state.q[2]) - self.ground if self.floating_base else math.inf
        if height < self.fall_height:
            return Failure(
                "fall",
                t,
                f"the robot fell: base height {height:.3f} m above the ground "
                f"at t={t:.3f} s (threshold {self.fall_height:.3g} m)",
            )
        for name, cmd in contacts.items():
            if not cmd.carries_load or contact_fz.get(name, 0.0) >= opts.contact_lost_force:
                self._lost_since.pop(name, None)
                continue
            since = self._lost_since.setdefault(name, t)
            if t - since >= opts.contact_lost_time:
                return Failure(
                    "contact_lost",
                    t,
                    f"contact '{name}' (body {self.bodies.get(name, '?')}) carries no force since "
                    f"t={since:.3f} s although the scenario keeps it: the robot tipped or fell",
                )
        return None

    def watch(
        self,
        t: float,
        contacts: Mapping[str, ContactCommand],
        points: Mapping[str, NDArray[np.float64]],
    ) -> None:
        """Follow each loaded contact's points (k, 3; world, m) at ``t``; their centre
        (mean) is computed only for the first and last kept, by :meth:`slipping`."""
        for name, cmd in contacts.items():
            if not cmd.carries_load:
                self._track.pop(name, None)
                continue
            track = self._track.setdefault(name, deque())
            track.append((t, points[name].copy()))
            while track and track[0][0] < t - SLIP_WINDOW:
                track.popleft()

    def slipping(self) -> list[str]:
        """How each loaded contact that slid over the last :data:`SLIP_WINDOW` moved."""
        out = []
        for name, track in self._track.items():
            if len(track) < 2:
                continue
            (t0, first), (t1, last) = track[0], track[-1]
            d = float(np.linalg.norm(last.mean(axis=0)[:2] - first.mean(axis=0)[:2]))
            if d <= SLIP_DISTANCE:
                continue
            mu = self.frictions.get(name)
            friction = "" if mu is None else f"; the controller assumes μ = {mu:g}"
            if mu is not None and self.ground_friction is not None and self.ground_friction < mu:
                friction += f", the ground's is {self.ground_friction:g}"
            out.append(
                f"contact '{name}' slid {d * 1e3:.1f} mm in the {t1 - t0:.2f} s before while "
                f"carrying load{friction}"
            )
        return out

    def explain(self, failure: Failure) -> Failure:
        """``failure`` with the sliding contacts named, when some slid before it."""
        slips = self.slipping()
        if not slips:
            return failure
        return Failure(failure.kind, failure.time, f"{failure.message}; {'; '.join(slips)}")
