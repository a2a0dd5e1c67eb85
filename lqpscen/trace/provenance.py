"""Provenance of a run: what produced a trace, so two traces can say why they differ.

Everything is a string (Parquet schema metadata is ``bytes → bytes``).

How the PIQP instruction set is found: ``piqp/__init__.py`` (0.7) asks its
``piqp.instruction_set`` extension whether the CPU has AVX-512F, then AVX2, and
imports the first of ``piqp_python_avx512``, ``piqp_python_avx2``,
``piqp_python`` (generic) that loads, copying its names into ``piqp`` and
deleting the submodule attribute. ``piqp.__file__`` names ``__init__.py``, so it
tells nothing; but the import system keeps the loaded build in ``sys.modules``,
which is what we read (measured here: ``piqp.piqp_python_avx2`` on an AVX2-only
CPU). The CPU's answers (``instruction_set.avx2`` / ``avx512f``) are recorded
beside it as ``cpu_flags``. The package offers no switch to force a build; one
can only import ``piqp.piqp_python`` (generic) explicitly.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import platform
import sys
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version

#: Distributions whose versions are recorded as ``version/<dist>``.
VERSIONED = ("lqpscen", "pin", "piqp", "dartpy", "numpy", "scipy", "pyarrow", "rerun-sdk")

#: Environment variables that set thread counts of BLAS / OpenMP runtimes.
THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)

#: Keys compared by ``lqpscen diff`` (provenance section), in report order.
COMPARED_KEYS = (
    "robot",
    "urdf",
    "dt",
    "scenario_sha256",
    "scenario_path",
    "seed",
    *(f"version/{d}" for d in VERSIONED),
    "piqp_instruction_set",
    "cpu_flags",
    *(f"threads/{v}" for v in THREAD_VARS),
    "threadpoolctl",
    "platform",
    "python",
)

_PIQP_BUILDS = (
    ("piqp.piqp_python_avx512", "avx512"),
    ("piqp.piqp_python_avx2", "avx2"),
    ("piqp.piqp_python", "generic"),
)


def piqp_instruction_set() -> tuple[str, str]:
    """(build in use: ``avx512`` | ``avx2`` | ``generic`` | ``unknown``, CPU flags PIQP saw)."""
    try:
        piqp = importlib.import_module("piqp")
    except ImportError:
        return "not installed", ""
    flags = []
    isa = getattr(piqp, "instruction_set", None)
    for flag in ("avx2", "avx512f"):
        if isa is not None and bool(getattr(isa, flag, False)):
            flags.append(flag)
    build = "unknown"
    for module, name in _PIQP_BUILDS:
        # piqp deletes the module's attribute from its namespace but the import
        # system keeps it in sys.modules; the first one loaded is the one in use.
        if module in sys.modules:
            build = name
            break
    return build, ",".join(flags)


def _versions() -> dict[str, str]:
    out = {}
    for dist in VERSIONED:
        try:
            out[f"version/{dist}"] = version(dist)
        except PackageNotFoundError:
            out[f"version/{dist}"] = "not installed"
    return out


def _threadpools() -> str:
    """threadpoolctl's view of the loaded BLAS/OpenMP pools, if it is installed (optional)."""
    try:
        from threadpoolctl import threadpool_info  # type: ignore[import-not-found]
    except ImportError:
        return "threadpoolctl not installed"
    pools = [
        {k: str(p.get(k, "")) for k in ("internal_api", "num_threads", "version")}
        for p in threadpool_info()
    ]
    return json.dumps(pools, sort_keys=True)


def scenario_sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def collect_provenance(
    scenario_text: str,
    scenario_path: str | os.PathLike[str],
    extra: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """The provenance of a run, as ``{str: str}`` for :class:`~lqpscen.trace.writer.TraceWriter`.

    ``extra`` (robot, urdf, joints, dt, ...) is merged last and wins; its values
    must be strings already (JSON-encode lists yourself).
    """
    build, flags = piqp_instruction_set()
    out: dict[str, str] = {
        "scenario_text": scenario_text,
        "scenario_sha256": scenario_sha256(scenario_text),
        "scenario_path": os.fspath(scenario_path),
        **_versions(),
        "piqp_instruction_set": build,
        "cpu_flags": flags,
        **{f"threads/{v}": os.environ.get(v, "unset") for v in THREAD_VARS},
        "threadpoolctl": _threadpools(),
        "platform": platform.platform(),
        "python": platform.python_version(),
    }
    for key, value in (extra or {}).items():
        if not isinstance(value, str):
            from lqpscen.errors import TraceError

            raise TraceError(
                f"provenance value of '{key}' must be a string, got {type(value).__name__}"
            )
        out[key] = value
    return out
