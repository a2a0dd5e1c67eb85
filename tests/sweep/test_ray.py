"""The Ray backend (lqpscen/sweep/runner.py): a 4-variant sweep through a local Ray
instance brings back every run directory and row, and its traces equal the local
backend's bit for bit. Ray's start-up takes tens of seconds on 2 cores, so this runs only
when asked for, as CI does (``.ci/run``), with Ray installed (the ``ray`` extra):
``LQPSCEN_TEST_RAY=1 uv run --extra ray pytest -q -n0 tests/sweep/test_ray.py``."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from lqpscen import api

if os.environ.get("LQPSCEN_TEST_RAY") != "1":
    pytest.skip("Ray's sweep test runs with LQPSCEN_TEST_RAY=1 (.ci/run)", allow_module_level=True)
pytest.importorskip("ray")

ROOT = Path(__file__).resolve().parents[2]
STAND = ROOT / "scenarios" / "stand.toml"
PARAMS = {"tasks.balance.stiffness": [30.0, 60.0], "tasks.posture.weight": [0.01, 0.1]}
TIMING = {"wall_time", "variant_time", "run_time", "real_time_factor", "worker_rss_mib", "cpu_time"}
CLOCKS = {"solver/solve_ms", "step_ms"}


def _rows(result) -> list[dict]:
    return [
        {
            k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in r.items()
            if k not in TIMING
        }
        for r in result.rows
    ]


def test_ray_sweep_equals_the_local_one_bit_for_bit(tmp_path: Path) -> None:
    local = api.sweep(STAND, PARAMS, tmp_path / "local", duration=0.02, jobs=2)
    ray = api.sweep(STAND, PARAMS, tmp_path / "ray", duration=0.02, jobs=2, backend="ray")
    assert [r["status"] for r in ray.rows] == ["ok"] * 4
    assert _rows(ray) == _rows(local)
    for r in ray.rows:
        a = api.open_run(tmp_path / "ray" / "variants" / r["variant"] / "run")
        b = api.open_run(tmp_path / "local" / "variants" / r["variant"] / "run")
        assert a.summary["status"] == "ok" and (a.directory / "summary.json").exists()
        assert a.trace.columns == b.trace.columns and len(a.trace) == 10
        differ = [
            c
            for c in a.trace.columns
            if not np.array_equal(a.trace.array(c), b.trace.array(c), equal_nan=True)
        ]
        assert set(differ) <= CLOCKS
