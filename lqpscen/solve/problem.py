"""The quadratic program as a value: built by the assembly, consumed by a solver,
saved to ``.npz`` so that one control step can be replayed in isolation.

Convention (the one PIQP uses)::

    minimise    ½ xᵀ P x + cᵀ x
    subject to  A x = b
                h_l ≤ G x ≤ h_u
                x_l ≤ x ≤ x_u

Infinite bounds mean "no bound". ``blocks`` names slices of ``x`` (``"vdot"``,
``"f/l_foot"``, ...) so a saved problem stays readable; ``meta`` holds
JSON-serialisable facts about where it came from (level, time, task names).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from lqpscen.errors import SolverError

FloatArray = NDArray[np.float64]

_ARRAYS = ("P", "c", "A", "b", "G", "h_l", "h_u", "x_l", "x_u")


@dataclass
class QP:
    """One quadratic program (see the module docstring for the convention).

    ``P`` (n×n, symmetric), ``c`` (n,), ``A`` (m_eq×n), ``b`` (m_eq,), ``G``
    (m_in×n), ``h_l``/``h_u`` (m_in,), ``x_l``/``x_u`` (n,). Empty constraint sets
    are arrays with zero rows, never ``None``, so shapes are always checkable.
    """

    P: FloatArray
    c: FloatArray
    A: FloatArray
    b: FloatArray
    G: FloatArray
    h_l: FloatArray
    h_u: FloatArray
    x_l: FloatArray
    x_u: FloatArray
    blocks: dict[str, slice] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.c.shape[0])

    @property
    def n_eq(self) -> int:
        return int(self.b.shape[0])

    @property
    def n_in(self) -> int:
        return int(self.h_l.shape[0])

    @property
    def name(self) -> str:
        """The level name from ``meta`` (used in error messages)."""
        return str(self.meta.get("level", "qp"))

    def check(self) -> None:
        """Raise :class:`SolverError` if shapes disagree or any input is NaN/inf
        where only finite numbers make sense (bounds may be infinite, not NaN)."""
        self.check_shapes()
        self.check_values()

    def check_shapes(self) -> None:
        """Raise :class:`SolverError` if the arrays' shapes disagree."""
        n, m_eq, m_in = self.n, self.n_eq, self.n_in
        P, A, G, h_u, x_l, x_u = self.P, self.A, self.G, self.h_u, self.x_l, self.x_u
        # one tuple comparison on the hot path; the per-array message only on failure
        if (P.shape, A.shape, G.shape, h_u.shape, x_l.shape, x_u.shape) != (
            (n, n),
            (m_eq, n),
            (m_in, n),
            (m_in,),
            (n,),
            (n,),
        ):
            shapes = {
                "P": (n, n),
                "A": (m_eq, n),
                "G": (m_in, n),
                "h_u": (m_in,),
                "x_l": (n,),
                "x_u": (n,),
            }
            for key, shape in shapes.items():
                got = getattr(self, key).shape
                if got != shape:
                    raise SolverError(
                        f"QP '{self.name}': {key} has shape {got}, expected {shape}",
                        status="invalid_input",
                        problem=self,
                    )

    def check_values(self) -> None:
        """Raise :class:`SolverError` if any input is NaN/inf where only finite
        numbers make sense (bounds may be infinite, not NaN)."""
        P, c, A, b, G = self.P, self.c, self.A, self.b, self.G
        h_l, h_u, x_l, x_u = self.h_l, self.h_u, self.x_l, self.x_u
        # Fast path: a sum is finite iff no entry is NaN/inf (barring overflow,
        # which only sends us to the exact per-array check below).
        total = float(P.sum()) + float(c.sum()) + float(A.sum()) + float(b.sum()) + float(G.sum())
        # lower bounds may hold −inf, upper ones +inf, never the other sign
        lower = float(h_l.sum()) + float(x_l.sum())
        upper = float(h_u.sum()) + float(x_u.sum())
        if math.isfinite(total) and lower == lower and upper == upper:  # x == x: not NaN
            return
        for key in ("P", "c", "A", "b", "G"):
            arr = getattr(self, key)
            if not np.all(np.isfinite(arr)):
                bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
                raise SolverError(
                    f"QP '{self.name}': {key} has {bad} non-finite entries; refusing to solve",
                    status="non_finite_input",
                    problem=self,
                )
        for key in ("h_l", "h_u", "x_l", "x_u"):
            if np.any(np.isnan(getattr(self, key))):
                raise SolverError(
                    f"QP '{self.name}': {key} has NaN entries; refusing to solve",
                    status="non_finite_input",
                    problem=self,
                )
        for key, sign in (("h_l", 1.0), ("x_l", 1.0), ("h_u", -1.0), ("x_u", -1.0)):
            if np.any(getattr(self, key) * sign == np.inf):
                raise SolverError(
                    f"QP '{self.name}': {key} has {'+' if sign > 0 else '-'}inf entries "
                    "(an empty feasible set); refusing to solve",
                    status="non_finite_input",
                    problem=self,
                )

    def objective(self, x: FloatArray) -> float:
        """½ xᵀPx + cᵀx."""
        return float(x @ (0.5 * (self.P @ x) + self.c))

    def violation(self, x: FloatArray) -> dict[str, float]:
        """Largest violation of each constraint kind at ``x`` (0 when satisfied)."""
        gx = self.G @ x
        return {
            "eq": float(np.max(np.abs(self.A @ x - self.b), initial=0.0)),
            "ineq": float(np.max(np.maximum(self.h_l - gx, gx - self.h_u), initial=0.0)),
            "bounds": float(np.max(np.maximum(self.x_l - x, x - self.x_u), initial=0.0)),
        }

    def save(self, path: str | Path) -> Path:
        """Write the problem to ``path`` (``.npz``); returns the path written."""
        path = Path(path)
        if path.suffix != ".npz":  # numpy would append it silently
            path = path.with_name(path.name + ".npz")
        np.savez(path, **self._arrays())  # type: ignore[arg-type]
        return path

    def write(self, file: BinaryIO) -> None:
        """Write the problem to an open binary ``file``, as :meth:`save` does (for a
        caller that writes the file atomically)."""
        np.savez(file, **self._arrays())  # type: ignore[arg-type]

    def _arrays(self) -> dict[str, Any]:
        arrays: dict[str, Any] = {key: np.asarray(getattr(self, key)) for key in _ARRAYS}
        blocks = {name: [s.start, s.stop] for name, s in self.blocks.items()}
        header = json.dumps({"blocks": blocks, "meta": self.meta}, default=_json_default)
        arrays["header"] = np.array(header)
        return arrays

    @classmethod
    def load(cls, path: str | Path) -> QP:
        """Read a problem written by :meth:`save`."""
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                arrays = {key: np.array(data[key], dtype=np.float64) for key in _ARRAYS}
                header = json.loads(str(data["header"]))
        except (OSError, KeyError, ValueError) as exc:
            raise SolverError(f"cannot read QP file '{path}': {exc}", status="unreadable") from exc
        blocks = {name: slice(int(a), int(b)) for name, (a, b) in header["blocks"].items()}
        return cls(**arrays, blocks=blocks, meta=header["meta"])


def _json_default(obj: object) -> object:
    # meta may carry numpy scalars or arrays; store them as plain numbers/lists
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)
