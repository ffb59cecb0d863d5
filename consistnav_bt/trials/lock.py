"""One live run per results folder: an exclusive ``flock`` on ``DIR/.lock``.

Two processes appending to one ``episodes.jsonl`` (a ``--resume`` started while the first
run is still going, or two ``ablate`` on one folder) would run episodes twice and race on
their trace and snapshot files. So every run takes :class:`FolderLock` on its folder before
it reads or writes anything there, and holds it until it ends::

    from consistnav_bt.trials.lock import FolderLock
    with FolderLock("runs/val"):
        ...   # the only live run on runs/val

The lock is ``fcntl.flock(LOCK_EX | LOCK_NB)`` on ``DIR/.lock``, which also holds the
holder's pid (for the message only). The kernel releases a ``flock`` when its holder ends,
however it ends (SIGKILL included), so a dead run never leaves the folder locked; the
``.lock`` file itself stays and means nothing without a live holder. A second run on a held
folder is refused at once (no waiting), with one line naming the folder and the holder::

    runs/val: error[run-locked]: another run (pid 4242) is using this folder; wait for it
    to end, or use another --out

The lock's file descriptor is not inherited by worker processes (Python opens files
non-inheritable), so only the run's own process holds it.
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path

from consistnav_bt.errors import InputError

LOCK_FILE = ".lock"


class FolderLock:
    """An exclusive lock on a results folder (see the module docstring).

    Args:
        root: the folder; it must exist (:meth:`acquire` does not create it).
    """

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.path = self.root / LOCK_FILE
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> "FolderLock":
        """Take the lock, or raise ``error[run-locked]`` if a live run holds it."""
        if self._fd is not None:
            return self
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"cannot create the lock file {self.path}: "
                             f"{exc.strerror or exc}", str(self.root), code="bad-out") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _read_pid(fd)
            os.close(fd)
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise InputError(f"cannot lock {self.path}: {exc.strerror or exc}",
                                 str(self.root), code="bad-out") from None
            who = f"pid {holder}" if holder else "a process whose pid is not recorded"
            raise InputError(f"another run ({who}) is using this folder; wait for it to end, "
                             f"or use another --out", str(self.root), code="run-locked") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock (idempotent). The ``.lock`` file stays."""
        if self._fd is None:
            return
        try:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        return int(text) if text.isdigit() else None
    except OSError:
        return None
