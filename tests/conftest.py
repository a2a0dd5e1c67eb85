"""Test-wide settings: one BLAS/OpenMP thread, as ``lqpscen`` runs use.

Set here, before any test module imports numpy, so in-process runs are as
deterministic and as fast on 2 shared cores as the CLI's (``lqpscen.cli``)."""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
