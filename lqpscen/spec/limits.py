"""What a scenario may ask of the machine: the bounds that keep every input, however
hostile, a located error in bounded time and memory (README, "The scenario language").

Two kinds of bound:

- fixed ones, part of the language: the nesting depth of a document
  (:data:`MAX_DEPTH`), how much YAML aliases may add (:data:`MAX_ALIAS_VALUES`), and the
  ranges of the numbers that size work — priority levels, friction-cone facets,
  contact points, waypoints, footsteps, solver iterations, the control period (the
  models carry them as field bounds, so the JSON Schema shows them too);
- resource bounds, which a user with a bigger machine or a special study may change
  through the environment (:class:`Limits`): the file size read before parsing, the
  number of simulation steps a run may take, and the smallest simulation step.

Why these values: a bundled scenario is under 5 kB, nests 6 levels deep and runs
under 10⁴ simulation steps of 1 ms; the fixed bounds lie well above what the bundled
versions of the paper's experiments use (3 priority levels, 4-facet cones, 8 contact
points), the depth ten times and every resource bound a hundred times above what the
bundled scenarios need (``tests/spec/test_hostile.py`` checks the last two).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

from lqpscen.errors import UsageError

#: Arrays and tables (mappings and sequences) may enclose one another this deep; the
#: document itself is level 0. Checked on the raw text before any parser sees it
#: (toml-rs crashes on arrays nested a few thousand deep).
MAX_DEPTH = 64
#: Values (scalars, mappings, sequences) that YAML aliases may add to a document once
#: expanded: an alias of an alias of ... grows exponentially (an "alias bomb").
MAX_ALIAS_VALUES = 100_000
#: The highest priority level (0 = highest): at most 64 levels.
MAX_LEVEL = 63
#: Facets of a linearised friction cone (paper eq. 6; 4 is usual, beyond 16 the
#: linearisation error is under 2 %).
MAX_FACETS = 32
#: Points of one contact (a sole box has 4).
MAX_CONTACT_POINTS = 64
#: Waypoints of one reference.
MAX_WAYPOINTS = 10_000
#: Footsteps of a walk, explicit or generated.
MAX_FOOTSTEPS = 1_000
#: Longest ZMP preview horizon (s); Kajita et al. use 1.6 s.
MAX_PREVIEW_HORIZON = 10.0
#: Iteration limit of the QP solver per solve.
MAX_SOLVER_ITERATIONS = 10_000
#: Control period bounds (s): 10 kHz to 10 Hz.
MIN_CONTROL_DT = 1e-4
MAX_CONTROL_DT = 0.1
#: Longest simulation step (s).
MAX_SIMULATION_DT = 0.1

#: Environment variables of the resource bounds.
MAX_FILE_SIZE_ENV = "LQPSCEN_MAX_FILE_SIZE"
MAX_STEPS_ENV = "LQPSCEN_MAX_STEPS"
MIN_SIMULATION_DT_ENV = "LQPSCEN_MIN_SIM_DT"


@dataclass(frozen=True)
class Limits:
    """Resource bounds of loading and checking a scenario.

    - ``max_file_size``: bytes of a scenario file, checked before it is read
      (default 1 MiB, a hundred times the largest bundled scenario);
    - ``max_steps``: simulation steps of a run, ``scenario.duration / simulation.dt``
      (default 2·10⁶: 2000 s at 1 ms, about 50 min of computing here and up to
      2.8 GB of trace in memory when the controller runs at every step);
    - ``min_simulation_dt``: the smallest simulation step (s) (default 10⁻⁵ s: a
      finer step makes one 2 ms control period cost hundreds of simulator steps).
    """

    max_file_size: int = 1 << 20
    max_steps: int = 2_000_000
    min_simulation_dt: float = 1e-5

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] | None = None) -> Limits:
        """The defaults, each replaced by its environment variable when set
        (:data:`MAX_FILE_SIZE_ENV`, :data:`MAX_STEPS_ENV`, :data:`MIN_SIMULATION_DT_ENV`);
        a value out of range is a :class:`~lqpscen.errors.UsageError` naming it."""
        env = os.environ if environ is None else environ
        out = cls()
        size = _whole(env, MAX_FILE_SIZE_ENV, "a whole number of bytes >= 1")
        steps = _whole(env, MAX_STEPS_ENV, "a whole number of steps >= 1")
        raw = env.get(MIN_SIMULATION_DT_ENV, "").strip()
        min_dt = out.min_simulation_dt
        if raw:
            try:
                min_dt = float(raw)
            except ValueError:
                min_dt = math.nan
            if not (math.isfinite(min_dt) and 0 < min_dt <= MAX_SIMULATION_DT):
                raise UsageError(
                    f"{MIN_SIMULATION_DT_ENV}={raw!r}: expected a number of seconds in "
                    f"(0, {MAX_SIMULATION_DT:g}]"
                )
        return cls(
            max_file_size=out.max_file_size if size is None else size,
            max_steps=out.max_steps if steps is None else steps,
            min_simulation_dt=min_dt,
        )


def _whole(env: Mapping[str, str], name: str, expected: str) -> int | None:
    raw = env.get(name, "").strip()
    if not raw:
        return None
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value < 1:
        raise UsageError(f"{name}={raw!r}: expected {expected}")
    return value


__all__ = [
    "MAX_ALIAS_VALUES",
    "MAX_CONTACT_POINTS",
    "MAX_CONTROL_DT",
    "MAX_DEPTH",
    "MAX_FACETS",
    "MAX_FILE_SIZE_ENV",
    "MAX_FOOTSTEPS",
    "MAX_LEVEL",
    "MAX_PREVIEW_HORIZON",
    "MAX_SIMULATION_DT",
    "MAX_SOLVER_ITERATIONS",
    "MAX_STEPS_ENV",
    "MAX_WAYPOINTS",
    "MIN_CONTROL_DT",
    "MIN_SIMULATION_DT_ENV",
    "Limits",
]
