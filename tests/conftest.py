"""Test-wide settings and fixtures.

One BLAS/OpenMP thread, as ``lqpscen`` runs use: set here, before any test module
imports numpy, so in-process runs are as deterministic and as fast on 2 shared cores
as the CLI's (``lqpscen.cli``). For that reason the fixtures below import numpy,
Pinocchio and the package only when first used.

The names cache (``lqpscen.model.names_cache``) lives in a temporary directory of the
test process (``XDG_CACHE_HOME``), never in the user's home.

Fixtures shared by the test directories: the iCub (free-floating and fixed), loaded
once per session, seeded random states, and a loader of the scripts in ``tools/``."""

from __future__ import annotations

import atexit
import importlib.util
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import pytest

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# lqpscen's on-disk caches (lqpscen.model.names_cache) go to a directory of this test
# process, never the user's: set before any test runs, inherited by CLI subprocesses
_cache_home = tempfile.mkdtemp(prefix="lqpscen-test-cache-")
atexit.register(shutil.rmtree, _cache_home, ignore_errors=True)
os.environ["XDG_CACHE_HOME"] = _cache_home
os.environ.pop("LQPSCEN_NO_CACHE", None)

if TYPE_CHECKING:
    from lqpscen.model import Robot, State

TOOLS = Path(__file__).resolve().parents[1] / "tools"


def load_tool(name: str) -> ModuleType:
    """The script ``tools/<name>.py`` (``tools/`` is not a package) loaded afresh as the
    module ``name``; registered in ``sys.modules`` as an import would (dataclasses look
    their module up there)."""
    spec = importlib.util.spec_from_file_location(name, TOOLS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def tool_script() -> Callable[[str], ModuleType]:
    """:func:`load_tool`, for the tests of the scripts in ``tools/``."""
    return load_tool


@pytest.fixture(scope="session")
def icub() -> Robot:
    from lqpscen.model import Robot

    return Robot.icub()


@pytest.fixture(scope="session")
def icub_fixed() -> Robot:
    from lqpscen.model import Robot

    return Robot.icub(floating_base=False)


def _random_state(robot: Robot, seed: int) -> State:
    """Random base pose (position within 1 m, uniform orientation), joints uniform within
    their limits, velocities ~ N(0, 1)."""
    import numpy as np
    import pinocchio as pin

    from lqpscen.model import State

    rng = np.random.default_rng(seed)
    q = pin.neutral(robot.model)
    if robot.floating_base:
        q[:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    lim = robot.limits
    q[robot.nq - robot.na :] = rng.uniform(lim.q_min, lim.q_max)
    return State(q, rng.normal(size=robot.nv))


@pytest.fixture(scope="session")
def random_state() -> Callable[[Robot, int], State]:
    """``random_state(robot, seed)``: a seeded random state (see ``_random_state``)."""
    return _random_state
