"""Workers never outlive the trial that started them.

A ``consistnav-bt trial`` killed with SIGKILL or SIGTERM cannot tell its workers to stop.
Left alone, a worker would finish its episode, write its trace and snapshot into a folder
that an immediate ``--resume`` is already writing to, and die on a broken pipe. So each
local worker calls :func:`die_with_parent` first thing:

1. on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (through :mod:`ctypes`): the kernel kills
   the worker the moment its parent ends, whatever the worker is doing (a C call, a sleep);
2. then it checks that the parent is still the one it was started by (the parent may have
   died between the fork and the ``prctl``, in which case the signal will never come);
3. and, everywhere (the fallback where ``prctl`` is missing, e.g. macOS), a daemon thread
   that polls :func:`os.getppid` every ``poll`` seconds and ends the process with
   ``os._exit`` when the parent changed (the worker was re-parented: its parent died).

::

    from consistnav_bt.trials.parent import die_with_parent
    die_with_parent(parent_pid)     # in the child, before any work
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1

#: The exit status of a worker that ended because its parent was gone.
ORPHAN_EXIT = 70


def set_parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only).

    Returns True if the request was accepted, False where ``prctl`` is not available.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent_pid: int, poll: float) -> None:
    event = threading.Event()
    while not event.wait(poll):
        if os.getppid() != parent_pid:
            os._exit(ORPHAN_EXIT)


def die_with_parent(parent_pid: int, poll: float = 0.5) -> None:
    """Make this process end when ``parent_pid`` (its parent) does (see the module docstring)."""
    set_parent_death_signal(signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        os._exit(ORPHAN_EXIT)
    threading.Thread(target=_watch, args=(parent_pid, poll), name="parent-watch",
                     daemon=True).start()
