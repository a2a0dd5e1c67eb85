"""Are the golden traces stable against last-bit differences? (README, "What a golden
failure means")

Across machines, PIQP's AVX2 and AVX-512 builds and BLAS differ in the last bits
and a simulation can amplify that. This tool mimics it: it perturbs the initial
joint angles by ``eps`` (rad, seeded Gaussian), runs the scenario for the golden
trace's duration and checks the result against ``tests/golden`` with the stored
tolerances. Prints one line per scenario and the worst channels' scores (multiples
of their tolerance: < 1 passes).

    uv run python tools/golden_stability.py [--eps 1e-12] [--dir tests/golden] SCENARIO...
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.control.result import RunOptions  # noqa: E402
from lqpscen.control.run import compile_scenario, run_scenario  # noqa: E402
from lqpscen.trace.golden import GoldenResult, check_golden, golden_path  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402


def perturbed_check(path: Path, golden_dir: Path, eps: float, seed: int = 0) -> GoldenResult:
    """Run ``path`` with its initial joint angles perturbed by ``eps`` and check it."""
    name = path.stem
    golden = Trace.load(golden_path(golden_dir, name))
    dt = float(golden.time[1] - golden.time[0])
    duration = float(golden.time[-1] + dt)
    scenario = api.validate(path)

    def compile_perturbed(sc):  # type: ignore[no-untyped-def]
        program = compile_scenario(sc)
        q = program.initial_state.q
        nq_base = q.shape[0] - program.robot.na
        q[nq_base:] += eps * np.random.default_rng(seed).standard_normal(program.robot.na)
        return program

    import lqpscen.control.run as run_module

    original = run_module.compile_scenario
    run_module.compile_scenario = compile_perturbed
    try:
        with tempfile.TemporaryDirectory() as tmp:
            out = run_scenario(
                scenario,
                Path(tmp) / name,
                options=RunOptions(duration=duration),
                recording=False,
                plots=False,
            )
            return check_golden(Trace.load(out.trace), golden_dir, name)
    finally:
        run_module.compile_scenario = original


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenarios", nargs="+", type=Path)
    parser.add_argument("--eps", type=float, default=1e-12, help="perturbation (rad)")
    parser.add_argument("--dir", type=Path, default=Path("tests/golden"))
    args = parser.parse_args()
    for path in args.scenarios:
        result = perturbed_check(path, args.dir, args.eps)
        print(f"eps={args.eps:g} {result.line()}")
        if result.report is not None:
            for c in result.report.channels[:3]:
                print(f"    {c.name}: max abs {c.max_abs:.3g}, {c.score:.2g} × tolerance")


if __name__ == "__main__":
    main()
