"""The one exception root of lqpscen and a subclass per pipeline stage.

Every error the library raises on purpose derives from :class:`LqpscenError`.
Messages name the offending item (file, key, task, joint, ...) and, where the
user picked from a finite set, the valid choices. The CLI maps each subclass to
an exit code in one place (``lqpscen.cli``).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass


class LqpscenError(Exception):
    """Root of every error lqpscen raises on purpose."""


@dataclass(frozen=True)
class Diagnostic:
    """One located problem in a scenario file.

    ``line`` and ``col`` are 1-based; 0 means "unknown" (e.g. an unreadable file).
    ``key`` is the dotted key path inside the document (``tasks.grab.frame``).
    """

    path: str
    line: int
    col: int
    message: str
    key: str = ""

    def __str__(self) -> str:
        if self.line > 0:
            return f"{self.path}:{self.line}:{self.col}: {self.message}"
        return f"{self.path}: {self.message}"


class SpecError(LqpscenError):
    """A scenario file is unreadable, malformed or semantically invalid.

    Carries every diagnostic found, not only the first.
    """

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


class UsageError(LqpscenError):
    """A command-line option or an environment variable has a value outside its valid
    range (the CLI exits 2). The message names the option or variable and the range."""


class ModelError(LqpscenError):
    """The robot model cannot be loaded or a name is not in it."""


class CompileError(LqpscenError):
    """A valid scenario cannot be turned into a controller program."""


class SolverError(LqpscenError):
    """A QP was not solved. Carries the problem and the solver's status so the
    step can be saved and replayed in isolation."""

    def __init__(self, message: str, *, status: str = "", problem: object | None = None):
        super().__init__(message)
        self.status = status
        self.problem = problem
        #: every level's QP of the step, the failing one last (the levels above it
        #: solved), when the solver was given a whole step
        self.levels: list[object] = [] if problem is None else [problem]


class SimulationError(LqpscenError):
    """The simulator failed or was given something it cannot simulate."""


class DivergenceError(SimulationError):
    """The simulation diverged: its state is no longer finite. A run ends with the
    failure kind ``non_finite`` (exit 5) and keeps its trace."""


class GeometryError(LqpscenError, ValueError):
    """A geometric value cannot be used: an array of the wrong shape, a quaternion that
    cannot be normalised (:mod:`lqpscen.maths`). Stages that know what the value is
    (an object's pose, the robot's base) re-raise it as their own error naming it."""


class OutputError(LqpscenError):
    """A run's outputs cannot be written where asked: the directory is not writable, not
    empty, in use by another run, its name too long, or the disk too full. Raised before
    any work is done; the CLI exits 2."""


class TraceError(LqpscenError):
    """A trace file is missing, corrupt, truncated or not a lqpscen trace."""


class IncompatibleTracesError(TraceError):
    """Two traces cannot be compared (different robots, joints, channels, time bases)."""


def did_you_mean(name: str, choices: Iterable[str], n: int = 3) -> str:
    """Return ``" (did you mean 'x'?)"``, ``" (did you mean 'x' or 'y'?)"`` or ``""``."""
    close = difflib.get_close_matches(name, list(choices), n=n, cutoff=0.6)
    if not close:
        return ""
    quoted = [f"'{c}'" for c in close]
    if len(quoted) == 1:
        return f" (did you mean {quoted[0]}?)"
    return f" (did you mean {', '.join(quoted[:-1])} or {quoted[-1]}?)"


def unknown_name(kind: str, name: str, choices: Iterable[str]) -> str:
    """Message for an unknown name: ``unknown frame 'l_hnd' (did you mean 'l_hand'?)``."""
    return f"unknown {kind} '{name}'{did_you_mean(name, choices)}"


def valid_names(name: str, choices: Iterable[str], limit: int = 40, closest: int = 10) -> str:
    """``valid: a, b, c`` — every choice when there are at most ``limit`` (in their order,
    sorted when unordered), else the ``closest`` most like ``name`` and how many there are."""
    ordered = sorted(choices) if isinstance(choices, set | frozenset) else list(choices)
    names = list(dict.fromkeys(ordered))
    if len(names) <= limit:
        return f"valid: {', '.join(names) or 'none'}"
    ranked = sorted(names, key=lambda c: (-difflib.SequenceMatcher(None, name, c).ratio(), c))
    return f"closest of {len(names)} valid: {', '.join(ranked[:closest])}"


def unknown_listed(kind: str, name: str, choices: Iterable[str]) -> str:
    """:func:`unknown_name` followed by :func:`valid_names`, for names picked on a robot
    (joints, frames, bodies): ``unknown joint 'l_kne' (did you mean 'l_knee'?); valid: …``."""
    names = choices if isinstance(choices, set | frozenset) else list(choices)
    return f"{unknown_name(kind, name, names)}; {valid_names(name, names)}"
