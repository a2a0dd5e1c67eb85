"""DART's contact-solver parameters against torque continuity and the measured ZMP:
one short run of a walk scenario per variant, one table row each.

    uv run python tools/dart_contact_study.py [SCENARIO] [--duration S] [--only NAME...]

Variants (each changes one thing from the defaults of ``lqpscen.sim.DartSimulator``:
Dantzig boxed LCP with PGS as its fallback, split impulse on, ODE collision detector,
1 ms step, contact error allowance 0.1 mm, constraint-force mixing 5e-3): ``pgs`` (PGS alone: the primary LCP solver, no fallback), ``dantzig-only`` (Dantzig
without its PGS fallback), ``no-split`` (split impulse off),
``matrix-free`` (DART's matrix-free contact solver enabled), ``fcl`` and ``bullet``
(collision detectors), ``dt-0.5ms`` and ``dt-2ms`` (simulation step; 2 ms is one
control period of the walks), ``allowance-0.1mm`` / ``allowance-1mm`` (DART's contact
error allowance; the simulator's default is now ``simulation.contact_error_allowance``
= 0.1 mm, so ``allowance-0`` is the old default), ``erp-0`` / ``erp-0.2`` (contact
error-reduction parameter, DART's 0.01), ``cfm-1e-5`` … ``cfm-2e-2`` (contact
constraint-force mixing; the simulator's default is now ``simulation.contact_force_mixing``
= 5e-3, so ``cfm-1e-5``, DART's own, is the old default), ``friction-5`` (the ground's and
every robot shape's Coulomb coefficient 5 instead of 1). dartpy 6.20 does not bind ``ContactConstraint``;
:mod:`lqpscen.sim.dart_contact` sets these process-wide parameters through DART's own
exported setters.

Figures per run, from its trace: the largest torque step per control step away from
contact switches (N·m) and how many exceed 1 N·m, the largest joint-velocity reversal
there (rad/s) and how many exceed 0.05 rad/s (:mod:`lqpscen.trace.continuity`), and the
RMS distance of DART's ZMP to the plan's between contact switches
(``tools/fig8_walk.py``'s :func:`zmp_error`), plus the wall time and the part of it
spent in ``DartSimulator.step`` (shared machine: noisy; compare variants run
alternately).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import dartpy as dart  # noqa: E402
from fig8_walk import zmp_error  # noqa: E402

from lqpscen.cli import main as lqpscen_main  # noqa: E402
from lqpscen.sim import dart_contact, dartsim  # noqa: E402
from lqpscen.trace.continuity import continuity_of  # noqa: E402
from lqpscen.trace.reader import Trace  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _pgs(world: Any) -> None:
    # dartpy cannot construct a PGS solver: the world's fallback one is taken
    cs = world.getConstraintSolver()
    pgs = cs.getSecondaryBoxedLcpSolver()
    cs.setSecondaryBoxedLcpSolver(None)
    cs.setBoxedLcpSolver(pgs)


def _dantzig_only(world: Any) -> None:
    world.getConstraintSolver().setSecondaryBoxedLcpSolver(None)


def _no_split(world: Any) -> None:
    world.getConstraintSolver().setSplitImpulseEnabled(False)


def _matrix_free(world: Any) -> None:
    cs = world.getConstraintSolver()
    options = cs.getMatrixFreeContactSolverOptions()
    options.mEnabled = True
    cs.setMatrixFreeContactSolverOptions(options)


def _bullet(world: Any) -> None:
    world.getConstraintSolver().setCollisionDetector(dart.collision.BulletCollisionDetector())


def _friction(mu: float) -> Callable[[Any], None]:
    """The ground's and every robot shape's Coulomb coefficient set to ``mu`` (DART takes
    the smaller of the two surfaces')."""

    def change(world: Any) -> None:
        for i in range(world.getNumSkeletons()):
            skel = world.getSkeleton(i)
            for body in skel.getBodyNodes():
                for k in range(body.getNumShapeNodes()):
                    dynamics = body.getShapeNode(k).getDynamicsAspect()
                    if dynamics is not None:
                        dynamics.setFrictionCoeff(mu)

    return change


def _contact_static(name: str, value: float) -> Callable[[Any], None]:
    """Set one of DART's ``ContactConstraint`` static parameters (process-wide) through
    :mod:`lqpscen.sim.dart_contact`, restored to DART's default after the run."""

    def change(world: Any) -> None:
        dart_contact.set_parameter(name, value)

    return change


def _contact_statics(**values: float) -> Callable[[Any], None]:
    """Several of DART's ``ContactConstraint`` static parameters at once."""

    def change(world: Any) -> None:
        for name, value in values.items():
            dart_contact.set_parameter(name, value)

    return change


#: name → (change of the DART world after construction, change of the scenario text)
VARIANTS: dict[str, tuple[Callable[[Any], None] | None, Callable[[str], str] | None]] = {
    "default": (None, None),
    "pgs": (_pgs, None),
    "dantzig-only": (_dantzig_only, None),
    "no-split": (_no_split, None),
    "matrix-free": (_matrix_free, None),
    "fcl": (None, lambda s: s.replace("[simulation]", '[simulation]\ncollision_detector = "fcl"')),
    "bullet": (_bullet, None),
    "dt-0.5ms": (
        None,
        lambda s: s.replace("[simulation]\ndt = 0.001", "[simulation]\ndt = 0.0005"),
    ),
    "dt-2ms": (None, lambda s: s.replace("[simulation]\ndt = 0.001", "[simulation]\ndt = 0.002")),
    "allowance-0": (_contact_static("error_allowance", 0.0), None),
    "allowance-0.1mm": (_contact_static("error_allowance", 1e-4), None),
    "allowance-1mm": (_contact_static("error_allowance", 1e-3), None),
    "erp-0": (_contact_static("error_reduction", 0.0), None),
    "cfm-1e-5": (_contact_static("constraint_force_mixing", 1e-5), None),
    "cfm-1e-4": (_contact_static("constraint_force_mixing", 1e-4), None),
    "cfm-1e-3": (_contact_static("constraint_force_mixing", 1e-3), None),
    "cfm-2e-3": (_contact_static("constraint_force_mixing", 2e-3), None),
    "cfm-3e-3": (_contact_static("constraint_force_mixing", 3e-3), None),
    "cfm-5e-3": (_contact_static("constraint_force_mixing", 5e-3), None),
    "cfm-1e-2": (_contact_static("constraint_force_mixing", 1e-2), None),
    "cfm-2e-2": (_contact_static("constraint_force_mixing", 2e-2), None),
    "cfm-1e-2-erp-0.1": (
        _contact_statics(constraint_force_mixing=1e-2, error_reduction=0.1),
        None,
    ),
    "friction-5": (_friction(5.0), None),
    "cfm-1e-2-allowance-1mm": (
        _contact_statics(constraint_force_mixing=1e-2, error_allowance=1e-3),
        None,
    ),
    "erp-0.2": (_contact_static("error_reduction", 0.2), None),
}


def run_variant(scenario: Path, name: str, duration: float, out: Path) -> dict[str, Any]:
    world_change, text_change = VARIANTS[name]
    text = scenario.read_text()
    if text_change is not None:
        changed = text_change(text)
        if changed == text:
            raise SystemExit(f"{scenario}: variant {name} found nothing to change")
        text = changed
    path = out / scenario.name
    path.write_text(text)
    original = dartsim.DartSimulator.__init__

    def patched(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        if world_change is not None:
            world_change(self._world)

    original_step = dartsim.DartSimulator.step
    stepping = [0.0]

    def timed_step(self: Any, n: int = 1) -> None:
        t = time.perf_counter()
        original_step(self, n)
        stepping[0] += time.perf_counter() - t

    dartsim.DartSimulator.__init__ = patched  # type: ignore[method-assign]
    dartsim.DartSimulator.step = timed_step  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        code = lqpscen_main(
            ["run", str(path), "--duration", str(duration), "--out", str(out / "run"),
             "--quiet", "--no-recording", "--no-plots"]
        )  # fmt: skip
        wall = time.perf_counter() - t0
    finally:
        dartsim.DartSimulator.__init__ = original  # type: ignore[method-assign]
        dartsim.DartSimulator.step = original_step  # type: ignore[method-assign]
        dart_contact.reset()
    trace = Trace.load(out / "run")
    c = continuity_of(trace)
    ts, vr = c.torque_step.elsewhere, c.velocity_reversal.elsewhere
    zmp = zmp_error(trace)
    return {
        "variant": name,
        "status": "ok" if code == 0 else f"exit {code}",
        "step_elsewhere": ts.value,
        "step_at": f"{ts.time:.3f} s {ts.joint}" if ts.value is not None else "-",
        "steps_over_goal": ts.over_goal,
        "reversal_elsewhere": vr.value,
        "reversals_over_goal": vr.over_goal,
        "zmp_rms_mm": None if zmp is None else zmp["rms"] * 1e3,
        "zmp_max_mm": None if zmp is None else zmp["max"] * 1e3,
        "wall_s": wall,
        "sim_s": stepping[0],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", type=Path, nargs="?", default=ROOT / "scenarios/walk_flat.toml")
    parser.add_argument("--duration", type=float, default=2.6)
    parser.add_argument("--only", nargs="*", choices=list(VARIANTS))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    for name in args.only or list(VARIANTS):
        with tempfile.TemporaryDirectory() as tmp:
            rows.append(run_variant(args.scenario.resolve(), name, args.duration, Path(tmp)))
        r = rows[-1]
        if not args.json:
            print(
                f"{r['variant']:12s} {r['status']:8s} step {r['step_elsewhere']:.3g} N·m "
                f"({r['step_at']}, {r['steps_over_goal']} > 1)  reversal "
                f"{r['reversal_elsewhere']:.3g} rad/s ({r['reversals_over_goal']} > 0.05)  "
                f"ZMP rms {r['zmp_rms_mm']:.2f} mm max {r['zmp_max_mm']:.1f} mm  "
                f"wall {r['wall_s']:.1f} s (DART {r['sim_s']:.2f} s)",
                flush=True,
            )
    if args.json:
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
