"""A case process dies with the worker that started it (standard library only, so it is armed at once).

The worker holds the case's lock and the case process inherits it (the same open file description), so an
orphaned case process would keep the case "running" for a resumed study. :func:`parent_watchdog` exits the
process as soon as its worker is gone: the Linux parent-death signal (prctl PR_SET_PDEATHSIG) when the worker
started it from its main thread, plus a check of the parent pid at once and every ``interval`` seconds (which
also catches a worker that died before this process got here). It must run before any heavy import: the
study service's modules take about a second to import (pandas, pydantic), and a study killed in that window
left its case locked for that long (measured 1.18 s for ``import mics_study.runner``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time

PARENT_GONE_EXIT_CODE = 70
"""Exit code of a case process whose worker died."""


def request_parent_death_signal() -> None:
    """Linux: ask the kernel to SIGKILL this process when its parent thread exits (prctl PR_SET_PDEATHSIG)."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(Exception):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # 1 = PR_SET_PDEATHSIG


def parent_watchdog(parent: int | None = None, interval: float = 0.2, death_signal: bool = False) -> None:
    """Exit the case process if the worker that started it dies (e.g. SIGKILL of the study).

    ``parent`` is the worker's pid as the worker passed it on the command line: comparing with it
    (not with the parent seen at start-up) also catches a worker that died before this process got
    here. Checked once immediately, then every ``interval`` seconds. With ``death_signal`` (the worker
    started this process from its main thread: the kernel signal fires when that *thread* exits) the
    Linux parent-death signal is requested as well, so the process dies with the worker at once.
    """
    parent = os.getppid() if parent is None else parent
    if death_signal:
        request_parent_death_signal()
    if os.getppid() != parent:
        os._exit(PARENT_GONE_EXIT_CODE)

    def watch() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent:
                os._exit(PARENT_GONE_EXIT_CODE)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()
