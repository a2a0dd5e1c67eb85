"""PNG plots of a trace and the diff overlay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from lqpscen.errors import TraceError
from lqpscen.trace import Trace, compare
from lqpscen.trace.synthetic import synthetic_trace
from lqpscen.viz.diffplot import write_diff_plot
from lqpscen.viz.plots import write_plots


@pytest.fixture(scope="module")
def trace() -> Trace:
    return synthetic_trace(steps=600)


def test_write_plots_writes_three_pngs(tmp_path: Path, trace: Trace) -> None:
    paths = write_plots(trace, tmp_path / "plots", joints=["l_knee", "r_knee"], tasks=None)
    assert [p.name for p in paths] == ["torques.png", "task_errors.png", "task_weights.png"]
    for p in paths:
        image = imread(p)
        assert image.shape[0] > 300 and image.shape[1] > 800
        assert np.ptp(image[..., :3]) > 0.5  # not a blank canvas
    assert sorted(x.name for x in (tmp_path / "plots").iterdir()) == sorted(p.name for p in paths)


def test_plots_without_tasks_and_unknown_names(tmp_path: Path) -> None:
    trace = synthetic_trace(steps=50, tasks=())
    assert [p.name for p in write_plots(trace, tmp_path)] == ["torques.png"]
    with pytest.raises(TraceError, match=r"unknown joint 'l_kne' \(did you mean 'l_knee'"):
        write_plots(trace, tmp_path, joints=["l_kne"])
    with pytest.raises(TraceError, match="unknown task 'grab'"):
        write_plots(trace, tmp_path, tasks=["grab"])


def test_diff_plot(tmp_path: Path, trace: Trace) -> None:
    data = {c: trace.array(c).copy() for c in trace.columns}
    data["tau/r_knee"][300:] += 0.5
    moved = Trace(data, trace.metadata, trace.events)
    report = compare(moved, trace)
    path = write_diff_plot(moved, trace, report, tmp_path / "d.png")
    assert imread(path).shape[0] > 200
