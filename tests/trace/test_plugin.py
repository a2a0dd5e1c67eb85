"""The pytest plugin, run in a throw-away pytest session (``pytester``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lqpscen.trace import Trace
from lqpscen.trace.synthetic import synthetic_writer

pytest_plugins = ["pytester"]

TEST_FILE = """
import pytest
from lqpscen.trace import Trace

RUNS = {runs!r}

@pytest.mark.lqpscen_golden(golden_dir={golden!r})
def test_stand(lqpscen_golden):
    lqpscen_golden.check(RUNS["current"], "stand")

def test_default_name_and_dir(lqpscen_golden):
    lqpscen_golden.check(Trace.load(RUNS["current"]))
"""


@pytest.fixture
def project(pytester: pytest.Pytester, tmp_path: Path) -> dict[str, Path]:
    runs = tmp_path / "runs"
    (runs / "ref").mkdir(parents=True)
    (runs / "moved").mkdir()
    ref = Trace.load(synthetic_writer(steps=300).write(runs / "ref" / "trace.parquet"))
    data = {c: ref.array(c).copy() for c in ref.columns}
    data["tau/l_knee"][200:] += 0.1  # one torque shifted by 0.1 N·m from t = 0.2 s on
    Trace(data, ref.metadata, ref.events).write(runs / "moved" / "trace.parquet")
    current = runs / "current"
    current.symlink_to(runs / "ref")
    golden = pytester.path / "golden_here"
    pytester.makepyfile(
        test_user=TEST_FILE.format(runs={"current": str(current)}, golden=str(golden))
    )
    return {"runs": runs, "current": current, "golden": golden}


def _run(pytester: pytest.Pytester, *args: str) -> pytest.RunResult:
    # hypothesis' plugin (also loaded from an entry point) would have its ~100
    # modules re-imported and assertion-rewritten by every in-process run.
    return pytester.runpytest("-p", "no:hypothesispytest", "-p", "no:cacheprovider", *args)


def _point_current_at(project: dict[str, Path], name: str) -> None:
    project["current"].unlink()
    project["current"].symlink_to(project["runs"] / name)


def test_plugin_update_check_and_failure(
    pytester: pytest.Pytester, project: dict[str, Path]
) -> None:
    # No golden yet: both tests fail and say how to create them.
    result = _run(pytester)
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(["*stand: MISSING golden trace*", "*--lqpscen-update-golden*"])

    result = _run(pytester, "--lqpscen-update-golden")
    result.assert_outcomes(passed=2)
    result.stdout.fnmatch_lines(
        [
            "*lqpscen golden traces updated*",
            "stand: created golden trace*",
            "test_default_name_and_dir: created*",
        ]
    )
    assert (project["golden"] / "stand.parquet").is_file()
    # The default directory is golden/ beside the test file, the default name the test's.
    assert (pytester.path / "golden" / "test_default_name_and_dir.parquet").is_file()

    _run(pytester).assert_outcomes(passed=2)

    _point_current_at(project, "moved")
    result = _run(pytester)
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(
        ["*stand: FAILED, 1 of * channels beyond tolerance from t = 0.2000 s*", "*tau/l_knee*"]
    )

    result = _run(pytester, "--lqpscen-update-golden")
    result.assert_outcomes(passed=2)
    result.stdout.fnmatch_lines(["stand: updated*1 beyond tolerance*", "*tau/l_knee: max abs 0.1*"])
    _run(pytester).assert_outcomes(passed=2)


def test_plugin_registers_marker_and_option(pytester: pytest.Pytester) -> None:
    result = _run(pytester, "--markers")
    result.stdout.fnmatch_lines(["@pytest.mark.lqpscen_golden(golden_dir=None, tolerances=None)*"])
    result = _run(pytester, "--help")
    result.stdout.fnmatch_lines(["*--lqpscen-update-golden*"])
