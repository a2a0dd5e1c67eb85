"""A pytest plugin for ``tools/bench_numba.py``'s measurement of the test suite with
the numba kernels in place: ``-p _numba_pytest`` (with ``tools`` on ``PYTHONPATH``)
applies :func:`_numba_kernels.apply` before the tests are collected."""

from __future__ import annotations

from typing import Any


def pytest_configure(config: Any) -> None:
    import _numba_kernels

    _numba_kernels.apply()
