"""The physical failure checks of a run: the robot fell, or a kept contact carries nothing.

- **fall**: a floating base lower than :attr:`RunOptions.fall_height` above the ground;
- **contact lost**: a contact the step command says must carry load
  (:attr:`lqpscen.tasks.ContactCommand.carries_load`: active, not being released,
  at its nominal force weight) on whose body the simulator measures less than
  :attr:`RunOptions.contact_lost_force` for :attr:`RunOptions.contact_lost_time` —
  the robot tipped over an edge of its support or fell.
"""

from __future__ import annotations

from collections.abc import Mapping

from lqpscen.control.result import Failure, RunOptions
from lqpscen.model import State
from lqpscen.tasks import ContactCommand


class FailureChecks:
    """Watches a run for a fall or a lost contact (one instance per run)."""

    def __init__(
        self,
        options: RunOptions,
        *,
        floating_base: bool,
        ground_height: float,
        bodies: Mapping[str, str],
    ) -> None:
        self.options = options
        self.floating_base = floating_base
        self.ground = ground_height
        #: contact name → the URDF body it is on
        self.bodies = dict(bodies)
        self._lost_since: dict[str, float] = {}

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
        height = float(state.q[2]) - self.ground
        if self.floating_base and height < opts.fall_height:
            return Failure(
                "fall",
                t,
                f"the robot fell: base height {height:.3f} m above the ground "
                f"at t={t:.3f} s (threshold {opts.fall_height} m)",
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
