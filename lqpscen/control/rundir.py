"""Run directories: created and checked before any work, never shared, never mixed.

- **Before the work**: the directory is created (or checked) and probed — it is a
  directory, writable, its name fits the file system, and (once the trace's size is
  known, before simulating) it has room for an estimate of the outputs — so that a run
  never simulates for nothing. Any problem is an :class:`~lqpscen.errors.OutputError`
  (the CLI's exit 2) naming the path.
- **Never shared**: a default directory ``runs/<name>-<YYYYmmdd-HHMMSS-µs>-<random>`` is
  created atomically (``mkdir`` fails if it exists, and another name is drawn); an
  explicit ``--out`` that holds files is refused unless ``overwrite`` (which clears it
  first, under the lock); a lock file (``.lock``, ``flock``) held for the whole run
  makes a second process writing the same directory fail at once, naming the first.
- **Never half-written**: :func:`write_text_atomically` writes under a temporary name
  unique to the process, fsyncs, renames, and fsyncs the directory.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import shutil
from datetime import datetime
from pathlib import Path
from types import TracebackType

from lqpscen.errors import OutputError
from lqpscen.trace.durable import unique_temp_path, write_bytes_atomically

#: The lock file of a run directory (held with flock while a run writes it).
LOCK_FILE = ".lock"
#: Room kept free beyond the estimate of a run's outputs (bytes): plots, recording meshes.
FREE_SPACE_MARGIN = 64 * 1024 * 1024
#: Longest scenario name kept in a default directory name (file systems allow 255 bytes).
MAX_NAME = 120


def write_text_atomically(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` durably (:mod:`lqpscen.trace.durable`: unique temporary
    name, fsync, rename, directory fsync)."""
    return write_bytes_atomically(path, text.encode("utf-8"))


def _name_max(directory: Path) -> int:
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def _existing_parent(path: Path) -> Path:
    p = path.absolute()
    while not os.path.exists(p) and p != p.parent:  # False, not an error, on a long name
        p = p.parent
    return p


def _check_names(path: Path) -> None:
    parent = _existing_parent(path)
    limit = _name_max(parent)
    for part in path.parts:
        if len(os.fsencode(part)) > limit:
            raise OutputError(
                f"run directory {path}: the name '{part[:40]}…' is {len(os.fsencode(part))} "
                f"bytes long; this file system allows {limit}"
            )


def default_run_path(name: str, root: Path = Path("runs")) -> Path:
    """A fresh default path ``root/<name>-<time to the µs>-<random>`` (not created)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return root / f"{name[:MAX_NAME]}-{stamp}-{secrets.token_hex(2)}"


class RunDirectory:
    """A run directory held by this process (a context manager releasing its lock).

    Create it with :meth:`create`; :meth:`check_space` before simulating."""

    def __init__(self, path: Path, lock_fd: int) -> None:
        self.path = path
        self._lock_fd: int | None = lock_fd

    # ------------------------------------------------------------------ creation
    @classmethod
    def create(
        cls,
        out: Path | None,
        scenario_name: str,
        *,
        root: Path = Path("runs"),
        overwrite: bool = False,
    ) -> RunDirectory:
        """The run directory ``out`` (or a fresh default under ``root``), created, locked
        and probed; raises OutputError naming the problem."""
        if out is None:
            for _ in range(100):
                path = default_run_path(scenario_name, root)
                _check_names(path)
                try:
                    _mkdir(path.parent, parents=True)
                    path.mkdir()  # atomic: fails if another run took this name
                except FileExistsError:
                    continue
                break
            else:  # pragma: no cover - 100 collisions of a µs stamp and a random suffix
                raise OutputError(f"could not create a fresh run directory under {root}")
        else:
            path = out
            _check_names(path)
            if path.exists() and not path.is_dir():
                raise OutputError(f"--out {path}: exists and is not a directory")
            _mkdir(path, parents=True)
        run = cls(path, _lock(path))
        try:
            if out is not None:
                stale = [p for p in path.iterdir() if p.name != LOCK_FILE]
                if stale and not overwrite:
                    shown = ", ".join(sorted(p.name for p in stale)[:5])
                    raise OutputError(
                        f"--out {path}: the directory is not empty ({shown}"
                        f"{', …' if len(stale) > 5 else ''}); choose another directory or "
                        "pass --overwrite to replace its contents"
                    )
                for p in stale:
                    if p.is_dir() and not p.is_symlink():
                        shutil.rmtree(p)
                    else:
                        p.unlink()
            run._probe()
        except BaseException:
            run.close()
            raise
        return run

    def _probe(self) -> None:
        probe = unique_temp_path(self.path / "probe")
        try:
            with open(probe, "wb") as f:
                f.write(b"lqpscen")
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise OutputError(
                f"run directory {self.path}: cannot write in it ({exc.strerror})"
            ) from None
        finally:
            with contextlib.suppress(OSError):
                probe.unlink()

    def check_space(self, estimate: int) -> None:
        """Refuse to start when the file system has less than ``estimate`` bytes (plus a
        margin) free; ``estimate`` is the outputs' size expected from the run's length."""
        free = shutil.disk_usage(self.path).free
        need = estimate + FREE_SPACE_MARGIN
        if free < need:
            raise OutputError(
                f"run directory {self.path}: {free / 1e6:.0f} MB free, the run's outputs "
                f"need about {need / 1e6:.0f} MB; free some space or choose another --out"
            )

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Release the lock (the lock file goes with it)."""
        fd, self._lock_fd = self._lock_fd, None
        if fd is None:
            return
        with contextlib.suppress(OSError):
            (self.path / LOCK_FILE).unlink()
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)

    def __enter__(self) -> RunDirectory:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _mkdir(path: Path, *, parents: bool) -> None:
    try:
        path.mkdir(parents=parents, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"run directory {path}: a file of that name is in the way") from None
    except OSError as exc:
        raise OutputError(f"run directory {path}: cannot create it ({exc.strerror})") from None


def _lock(path: Path) -> int:
    """Hold ``path/.lock`` exclusively; another process holding it is an OutputError."""
    try:
        fd = os.open(path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise OutputError(f"run directory {path}: cannot write in it ({exc.strerror})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        holder = ""
        with contextlib.suppress(OSError, ValueError):
            holder = f" (pid {int(os.pread(fd, 32, 0).decode().strip())})"
        os.close(fd)
        if exc.errno in (errno.EAGAIN, errno.EACCES):
            raise OutputError(
                f"run directory {path} is being written by another lqpscen run{holder}; "
                "choose another --out"
            ) from None
        raise OutputError(f"run directory {path}: cannot lock it ({exc.strerror})") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd
