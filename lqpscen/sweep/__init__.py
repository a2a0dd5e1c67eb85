"""Sweeps: many variants of a scenario, run on this machine's cores or a Ray cluster,
into one directory with a results table (``lqpscen sweep``, :func:`lqpscen.api.sweep`).

- :mod:`lqpscen.sweep.plan`     parameters, variants, sweep files
- :mod:`lqpscen.sweep.runner`   the sweep directory, resume, the backends
- :mod:`lqpscen.sweep.worker`   one variant's run, in a worker process
- :mod:`lqpscen.sweep.metrics`  the figures of each row
- :mod:`lqpscen.sweep.results`  results.parquet / .csv and the report's plots
"""

from __future__ import annotations

from lqpscen.sweep.metrics import METRIC_KINDS, MetricSpec
from lqpscen.sweep.plan import (
    Parameter,
    Plan,
    is_sweep_file,
    load_sweep_file,
    parameters_from,
    parse_set,
)
from lqpscen.sweep.runner import Progress, SweepResult, run_plan

__all__ = [
    "METRIC_KINDS",
    "MetricSpec",
    "Parameter",
    "Plan",
    "is_sweep_file",
    "Progress",
    "SweepResult",
    "load_sweep_file",
    "parameters_from",
    "parse_set",
    "run_plan",
]
