"""The case process: ``python -P -m mics_study.case_process DIRECTORY --solver REF --parent-pid PID [--lock-fd FD]
[--death-signal]``, started by a worker for one case (internal).

The parent watch (:mod:`mics_study.parent_watch`) is armed first, from the standard library alone; only then is
the rest of the service imported and the case run by :func:`mics_study.execution.case_process_main`.
"""

from __future__ import annotations

import argparse
import sys

from .parent_watch import parent_watchdog


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--parent-pid", type=int, default=None)
    parser.add_argument("--death-signal", action="store_true")
    early, _ = parser.parse_known_args(argv)
    parent_watchdog(early.parent_pid, death_signal=early.death_signal)
    from .execution import case_process_main

    return case_process_main(argv, watch_parent=False)


if __name__ == "__main__":
    sys.exit(main())
