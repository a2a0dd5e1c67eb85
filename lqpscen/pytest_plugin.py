"""pytest plugin: golden-trace checks inside a user's own test suite.

Registered through the ``pytest11`` entry point, so installing lqpscen makes it
available everywhere; it therefore imports nothing heavy at import time (the
trace machinery is imported when a test first uses the fixture).

Usage::

    import pytest

    @pytest.mark.lqpscen_golden(golden_dir="tests/golden")
    def test_stand(lqpscen_golden):
        run_dir = ...  # produce a run directory or a trace file
        lqpscen_golden.check(run_dir, "stand")

- ``lqpscen_golden.check(trace_or_run_dir, name=None, golden_dir=None, tolerances=None)``
  compares the trace with the golden trace ``<golden_dir>/<name>.parquet`` under
  the tolerances of ``<golden_dir>/tolerances.toml`` (or the built-in defaults),
  and fails the test with the diff table when it is beyond tolerance, when the
  traces are incompatible, or when the golden trace does not exist.
- With ``pytest --lqpscen-update-golden`` the same call (re)writes the golden
  trace instead; what changed is reported in the terminal summary, never
  silently.
- ``name`` defaults to the test's name; ``golden_dir`` to the marker's
  ``golden_dir``, then the ini option ``lqpscen_golden_dir`` (relative to the
  rootdir), then ``golden/`` beside the test file.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from lqpscen.trace.diff import Tolerances
    from lqpscen.trace.golden import GoldenResult
    from lqpscen.trace.reader import Trace

_UPDATE_OPTION = "--lqpscen-update-golden"
_CHANGES_KEY = pytest.StashKey[list[str]]()


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("lqpscen", "lqpscen golden traces")
    group.addoption(
        _UPDATE_OPTION,
        action="store_true",
        default=False,
        help="rewrite lqpscen golden traces instead of comparing with them",
    )
    parser.addini(
        "lqpscen_golden_dir",
        "directory of lqpscen golden traces, relative to the rootdir",
        default="",
    )


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        "lqpscen_golden(golden_dir=None, tolerances=None): settings of the "
        "lqpscen_golden fixture for this test (golden directory, tolerance file)",
    )
    config.stash[_CHANGES_KEY] = []


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    changes = config.stash.get(_CHANGES_KEY, [])
    if changes:
        terminalreporter.section("lqpscen golden traces updated")
        for text in changes:
            terminalreporter.write_line(text)


class GoldenFixture:
    """What the ``lqpscen_golden`` fixture returns; see the module docstring."""

    def __init__(self, request: pytest.FixtureRequest) -> None:
        self._request = request
        self.update: bool = bool(request.config.getoption(_UPDATE_OPTION))

    def _golden_dir(self, golden_dir: str | Path | None) -> Path:
        if golden_dir is not None:
            return Path(golden_dir)
        marker = self._request.node.get_closest_marker("lqpscen_golden")
        if marker is not None and marker.kwargs.get("golden_dir") is not None:
            return Path(marker.kwargs["golden_dir"])
        ini = str(self._request.config.getini("lqpscen_golden_dir") or "")
        if ini:
            return Path(self._request.config.rootpath) / ini
        return Path(self._request.node.path).parent / "golden"

    def _tolerances(self, tolerances: Tolerances | str | Path | None) -> Tolerances | None:
        from lqpscen.trace.diff import Tolerances, load_tolerances

        if tolerances is None:
            marker = self._request.node.get_closest_marker("lqpscen_golden")
            if marker is not None:
                tolerances = marker.kwargs.get("tolerances")
        if tolerances is None or isinstance(tolerances, Tolerances):
            return tolerances
        return load_tolerances(Path(tolerances))

    def check(
        self,
        trace_or_run_dir: Trace | str | Path,
        name: str | None = None,
        golden_dir: str | Path | None = None,
        tolerances: Tolerances | str | Path | None = None,
    ) -> GoldenResult | str:
        """Compare with (or, with ``--lqpscen-update-golden``, rewrite) a golden trace.

        Returns the :class:`~lqpscen.trace.golden.GoldenResult` of a passing
        check, or the text of what changed when updating; fails the test otherwise.
        """
        from lqpscen.trace.golden import check_golden, update_golden
        from lqpscen.trace.reader import Trace

        trace = (
            trace_or_run_dir
            if isinstance(trace_or_run_dir, Trace)
            else Trace.load(Path(trace_or_run_dir))
        )
        name = name or self._request.node.name.replace("[", "-").replace("]", "")
        directory = self._golden_dir(golden_dir)
        if self.update:
            text = update_golden(trace, directory, name)
            self._request.config.stash[_CHANGES_KEY].append(text)
            return text
        result = check_golden(trace, directory, name, self._tolerances(tolerances))
        if not result.passed:
            pytest.fail(result.explain(), pytrace=False)
        return result


@pytest.fixture
def lqpscen_golden(request: pytest.FixtureRequest) -> GoldenFixture:
    """Compare traces with golden traces, or rewrite them with ``--lqpscen-update-golden``."""
    return GoldenFixture(request)
