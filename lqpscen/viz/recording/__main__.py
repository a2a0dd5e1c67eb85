"""``python -m lqpscen.viz.recording TRACE OUT [--urdf URDF] [--package NAME=DIR ...]
[--package-dir DIR ...]``:
write the recording of a trace in a process of its own.

A run writes its recording this way (:mod:`lqpscen.control.run`) so that a recording
that cannot be written — a full disk makes the rerun stream wait forever — can be
stopped after a bounded time without losing the run's trace and summary. Exit 0 on
success; 1 with the error on stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

#: Marks the line of stderr that says why the recording failed (the parent reports it).
ERROR_PREFIX = "recording error: "


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lqpscen.viz.recording")
    parser.add_argument("trace", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--urdf", type=Path, default=None)
    parser.add_argument("--package", action="append", default=[], metavar="NAME=DIR")
    parser.add_argument("--package-dir", type=Path, action="append", default=[])
    args = parser.parse_args(argv)
    packages = {}
    for item in args.package:
        name, sep, d = item.partition("=")
        if not sep or not name:
            parser.error(f"--package expects NAME=DIR, got '{item}'")
        packages[name] = Path(d)
    from lqpscen.trace.reader import Trace
    from lqpscen.viz.recording import write_recording

    try:
        write_recording(
            Trace.load(args.trace), args.out, args.urdf, args.package_dir, packages=packages
        )
    except Exception as exc:  # reported to the parent run, which keeps its other outputs
        print(f"{ERROR_PREFIX}{type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        # rerun's stream, which could not write, would block the interpreter's exit on a
        # last flush of its own (a full disk: until the parent's timeout); the temporary
        # file is already gone, so leave without finalising
        os._exit(1)
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # skip the interpreter's teardown: a recording stream that could not write would
    # block it forever, flushing again (its file is already removed or renamed)
    os._exit(code)
