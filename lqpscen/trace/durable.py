"""Writing files so that they survive a crash: temporary names, fsync, rename.

A file is written under a temporary name in its destination directory, unique per
process and per call (``.<name>.<pid>.<random>.tmp``: two processes, or two writers in
one process, never share one), flushed and fsync'd, then renamed over its final
name, and the directory is fsync'd so that the rename itself is on disk. A reader
then sees the old file or the new one, never half of one, and after a power cut the
new file is either complete or absent. Where the operating system cannot fsync a
directory (Windows), that step is skipped.

``overwrite=False`` publishes with :func:`os.link`, which fails if the name exists,
so a file that appears between a check and the rename is not replaced either; on a
file system without hard links it falls back to a check then a rename.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from lqpscen.errors import TraceError


def unique_temp_path(path: Path) -> Path:
    """A fresh temporary sibling of ``path`` (same directory, so a rename is atomic)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def fsync_directory(directory: Path) -> None:
    """fsync ``directory`` so that renames and unlinks in it are durable (POSIX only)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # Windows cannot open a directory; nothing to do there
        return
    try:
        os.fsync(fd)
    except OSError:  # some file systems refuse fsync on a directory: nothing more to do
        pass
    finally:
        os.close(fd)


def publish(tmp: Path, path: Path, *, overwrite: bool) -> None:
    """Rename the complete, fsync'd ``tmp`` to ``path``; then fsync the directory.

    Without ``overwrite`` an existing ``path`` is a :class:`TraceError` naming it, and
    ``tmp`` is left for the caller to remove."""
    if overwrite:
        os.replace(tmp, path)
    else:
        try:
            os.link(tmp, path)
        except FileExistsError:
            raise TraceError(
                f"{path}: exists; not overwritten (choose another name, or overwrite)"
            ) from None
        except OSError:  # no hard links here (FAT, some network file systems)
            if os.path.lexists(path):
                raise TraceError(
                    f"{path}: exists; not overwritten (choose another name, or overwrite)"
                ) from None
            os.replace(tmp, path)
        else:
            tmp.unlink()
    fsync_directory(path.parent)


def write_atomically(
    path: str | os.PathLike[str],
    write: Callable[[BinaryIO], object],
    *,
    overwrite: bool = True,
) -> Path:
    """Create ``path`` with ``write(file)`` through a unique temporary name, fsync'd
    before the rename and the directory after. On any error nothing is left behind
    and an existing ``path`` is untouched."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not overwrite and os.path.lexists(out):  # fail before doing the work
        raise TraceError(f"{out}: exists; not overwritten (choose another name, or overwrite)")
    tmp = unique_temp_path(out)
    try:
        with tmp.open("xb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        publish(tmp, out, overwrite=overwrite)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    return out


def write_bytes_atomically(
    path: str | os.PathLike[str], data: bytes, *, overwrite: bool = True
) -> Path:
    """:func:`write_atomically` of ``data``."""
    return write_atomically(path, lambda f: f.write(data), overwrite=overwrite)
