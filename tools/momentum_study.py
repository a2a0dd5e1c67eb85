"""A centroidal angular-momentum task in the walks: DART's ZMP against the plan, and the
torque continuity it costs. One whole run per variant, one table row each.

    uv run python tools/momentum_study.py [SCENARIO] [--only NAME...] [--keep DIR]

Each variant adds to the scenario (``scenarios/walk_flat.toml`` by default, which now
carries the adopted variant ``xyz-w5-k3-s1.0-a0.4-crit``: study a copy without it) a
``momentum`` task regulating the angular momentum about the CoM to zero
(``ḣdes = Kp (0 − L)``, :mod:`lqpscen.tasks.momentum`) at level 1 with the weight,
stiffness Kp (1/s) and axes its name gives (``xyz-w5-k5``: all three axes, weight 5,
Kp 5), and may change the walk's ``swing.contact_ramp`` (``-r0.1``: 0.1 s) or set
``controller.joint_limits.damping = "critical"`` (``-crit``); ``-s0.8-a0.4``: the task's
weight starts at 0 and slides to the variant's over 0.8 s from t = 0.4 s (an event; ``-a``
defaults to 0). In a scenario whose walk
starts inactive (``walk.toml``: getting up from the chair first, which needs the
angular momentum to lean), the task starts at weight 0 and its weight slides to the
variant's over 0.3 s (smoothstep) in the event that activates the walk. ``base`` (and
``base-r0.1``, ``base-crit``) add no task.

Figures per run (the same as ``tools/dart_contact_study.py``): the RMS and largest
distance of DART's ZMP to the plan's between contact switches (``tools/fig8_walk.py``'s
:func:`zmp_error`), the largest torque step per control step away from events (N·m)
and how many rows exceed 1 N·m, the largest joint-velocity reversal there (rad/s) and
how many rows exceed 0.05 rad/s (:mod:`lqpscen.trace.continuity`).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fig8_walk import zmp_error  # noqa: E402

from lqpscen import api  # noqa: E402
from lqpscen.trace.continuity import continuity_of  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

VARIANTS = (
    "base",
    "base-r0.1",
    "base-crit",
    "xy-w0.5-k20",
    "xy-w5-k2",
    "xy-w5-k20",
    "xyz-w5-k5",
    "y-w5-k2-r0.1",
    "x-w5-k2-r0.1",
    "xy-w2-k2-r0.1",
    "xy-w5-k2-r0.1",
    "xyz-w2-k2-r0.1",
    "xyz-w5-k2-r0.1",
    "xyz-w3-k5-r0.1",
    "xyz-w5-k3-r0.1",
    "xyz-w5-k5-r0.1",
    "xyz-w5-k10-r0.1",
    "xyz-w5-k0-r0.1",
    "xyz-w5-k5-r0.1-crit",
    "xyz-w5-k3-r0.1-crit",
)

_NAME = re.compile(r"^(?:base|(?P<axes>x?y?z?)-w(?P<w>[\d.]+)-k(?P<k>[\d.]+))(?P<rest>.*)$")


def variant_text(text: str, name: str) -> str:
    """The scenario text with variant ``name``'s changes (module docstring)."""
    m = _NAME.match(name)
    if m is None:
        raise SystemExit(f"unknown variant '{name}' (e.g. {', '.join(VARIANTS[:4])})")
    rest = m.group("rest")
    if (m.group("axes") is not None and "[tasks.angular_momentum]" in text) or (
        "-crit" in rest and 'damping = "critical"' in text
    ):
        # walk_flat.toml and walk.toml carry the adopted variant: study a copy without it
        # (e.g. `git show 06770f6:scenarios/walk_flat.toml`, before it was adopted)
        raise SystemExit(
            f"variant '{name}': the scenario already has an 'angular_momentum' task or "
            "critical joint-limit damping; give a copy without them (docs/simulation.md)"
        )
    ramp = re.search(r"-r([\d.]+)", rest)
    if ramp:
        text, n = re.subn(r"contact_ramp = [\d.]+", f"contact_ramp = {ramp.group(1)}", text)
        if n != 1:
            raise SystemExit("the scenario has no single 'contact_ramp = ...' to change")
    if "-crit" in rest:
        text, n = re.subn(r"(joint_limits = \{[^}]*?)\s*\}", r'\1, damping = "critical" }', text)
        if n != 1:
            raise SystemExit("the scenario has no single inline 'joint_limits = {...}'")
    if m.group("axes") is None:
        return text
    weight = m.group("w")
    delayed = 'activate = ["walk"]' in text
    slide = re.search(r"-s([\d.]+)(?:-a([\d.]+))?", rest)
    if slide and not delayed:
        # an event of its own: the weight slides from 0 to the variant's
        at = slide.group(2) or "0.0"
        text += (
            f'\n[[events]]\nname = "momentum_in"\nat = {at}\n'
            "set_weight = { angular_momentum = "
            f'{{ to = {weight}, over = {slide.group(1)}, ease = "smoothstep" }} }}\n'
        )
        delayed = True
    elif delayed:
        text = text.replace(
            'activate = ["walk"]',
            'activate = ["walk"]\nset_weight = { angular_momentum = '
            f"{{ to = {weight}, over = {slide.group(1) if slide else 0.3}, "
            f'ease = "smoothstep" }} }}',
            1,
        )
    # a table appended after the events' array of tables: TOML allows it
    return (
        text
        + '\n[tasks.angular_momentum]\nkind = "momentum"\n'
        + "angular = { target = [0.0, 0.0, 0.0] }\n"
        + f'angular_axes = "{m.group("axes")}"\nlevel = 1\n'
        + f"weight = {0.0 if delayed else weight}\nstiffness = {m.group('k')}\n"
    )


def run_variant(scenario: Path, name: str, out: Path) -> dict[str, Any]:
    """One run of ``name``; its figures."""
    text = variant_text(scenario.read_text(encoding="utf-8"), name)
    # named as the scenario file, so its relative paths resolve as the original's
    sc = api.validate_text(text, str(scenario))
    run = api.run(sc, out / name, overwrite=True)
    trace = run.trace
    z = zmp_error(trace)
    c = continuity_of(trace)
    ts, vr = c.torque_step.elsewhere, c.velocity_reversal.elsewhere
    return {
        "variant": name,
        "status": run.status,
        "zmp_rms_mm": None if z is None else 1e3 * z["rms"],
        "zmp_max_mm": None if z is None else 1e3 * z["max"],
        "step": ts.value,
        "step_at": f"{ts.time:.3f} s {ts.joint}" if ts.value is not None else "-",
        "step_rows": ts.over_goal,
        "reversal": vr.value,
        "reversal_at": f"{vr.time:.3f} s {vr.joint}" if vr.value is not None else "-",
        "reversal_rows": vr.over_goal,
    }


def _f(x: float | None, fmt: str = ".3g") -> str:
    return "-" if x is None else format(x, fmt)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "walk_flat.toml"))
    p.add_argument("--only", nargs="+", metavar="NAME", help=f"variants (default: {VARIANTS})")
    p.add_argument("--keep", type=Path, help="keep the run directories here")
    args = p.parse_args(argv)
    scenario = Path(args.scenario).resolve()
    names = args.only or list(VARIANTS)
    print(
        "| variant | ZMP RMS / max (mm) | torque step elsewhere (N·m) | rows > 1 "
        "| reversal elsewhere (rad/s) | rows > 0.05 |"
    )
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep if args.keep is not None else Path(tmp)
        for name in names:
            r = run_variant(scenario, name, out)
            status = "" if r["status"] == "ok" else f" ({r['status']})"
            print(
                f"| {name}{status} | {_f(r['zmp_rms_mm'], '.1f')} / {_f(r['zmp_max_mm'], '.0f')} "
                f"| {_f(r['step'])} ({r['step_at']}) | {r['step_rows']} "
                f"| {_f(r['reversal'])} ({r['reversal_at']}) | {r['reversal_rows']} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
