"""``tools/fig8_walk.py``'s ZMP reference is the walk runtime's: each foot's ZMP point
is the centre of that foot's contact points (:mod:`lqpscen.walk.behaviour`), read from
the trace, not the iCub sole box's centre (TALOS's contact points are centred 5.5 mm
behind its sole frames, the iCub's box 26.5 mm ahead of its own)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from lqpscen.cli import main
from lqpscen.trace.reader import Trace

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def talos_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("talos_walk")
    code = main(
        ["run", str(ROOT / "scenarios/talos_walk.toml"), "--duration", "0.02", "--out",
         str(out), "--quiet", "--no-recording", "--no-plots"]
    )  # fmt: skip
    assert code == 0
    return out


def test_the_reference_before_the_first_step_is_the_centre_of_the_contact_points(
    talos_run: Path, tool_script: Callable[[str], ModuleType]
) -> None:
    fig8 = tool_script("fig8_walk")
    trace = Trace.load(talos_run)
    _, _, _, k0, _, ref = fig8._walk_plan(trace)
    # before the first step the plan holds the ZMP between the feet's ZMP points: the
    # mean of the centres of both feet's contact points
    centres = [
        np.mean(
            [[trace.array(f"contact/{c}/p{i}/{a}")[k0] for a in "xy"] for i in range(4)],
            axis=0,
        )
        for c in ("left_foot", "right_foot")
    ]
    expected = 0.5 * (centres[0] + centres[1])
    rows = ref[k0 + 1 :]
    assert len(rows) > 3
    np.testing.assert_allclose(rows, np.broadcast_to(expected, rows.shape), atol=1e-6)
    # the iCub box centre the plan defaults to would be 32 mm off on TALOS
    sole = trace.array("frame/left_sole_link/x")[k0]
    assert abs(expected[0] - sole - fig8.SOLE_BOX_CENTRE[0]) > 0.02
