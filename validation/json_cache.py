"""The validation scripts' cache of finished runs: one JSON file per run, read back instead of recomputed.

Each document that is a JSON object gets a ``provenance`` entry when it is written (:func:`mics_core.io.provenance`:
versions, git revision and whether the tracked files differed from it, host, UTC time, command), so a cached number
can be traced to the code that computed it; files written before this was so have none.

A file is written whole or not at all (a temporary file in the same directory, then ``os.replace``), so a script
killed mid-write leaves either the previous state or the finished file, never a torn one that the next run would fail
to read. Delete a file to recompute its run, or run a script with ``MICS_RECOMPUTE=1`` in its environment to recompute
every run it needs, once each (each file is replaced when its run finishes): from a checkout, a script otherwise
prints the committed results without running the solver. (A script's ``--cached-only`` listing, where it has one,
still shows only what is on disk.)
"""

from __future__ import annotations

import json
import time
from pathlib import Path
import os
from typing import Any, Callable

from mics_core.io import provenance
from mics_study.files import atomic_write_bytes


_WRITTEN: set[Path] = set()
"""Files this process wrote: read back even under ``MICS_RECOMPUTE`` (each run is recomputed once, not per request)."""


def reuse(path: Path) -> bool:
    """Whether the cached run at ``path`` is read back: it exists, and ``MICS_RECOMPUTE`` is not set or this process has
    already recomputed it (module docstring)."""
    path = Path(path).resolve()
    return path.exists() and (os.environ.get("MICS_RECOMPUTE", "") in ("", "0") or path in _WRITTEN)


def write(path: Path, document: Any, indent: int | None = 1) -> None:
    """Write ``document`` as JSON to ``path`` atomically (its directory is created if missing), with the study
    service's writer (:func:`mics_study.files.atomic_write_bytes`: fsynced, the permissions of the umask). NaN stays
    NaN, as ``json.dumps`` writes it. A dict ``document`` without a ``provenance`` key is written with one, the code
    and environment writing it (:func:`mics_core.io.provenance`); ``document`` itself is left as it is."""
    if isinstance(document, dict) and "provenance" not in document:
        document = {**document, "provenance": provenance()}
    atomic_write_bytes(Path(path), json.dumps(document, indent=indent).encode("utf-8"))
    _WRITTEN.add(Path(path).resolve())


def cached(path: Path, compute: Callable[[], Any], indent: int | None = 1,
           current: Callable[[Any], bool] | None = None) -> Any:
    """The JSON document at ``path`` if it exists (and ``current(document)`` holds, when given: an older format is
    recomputed, and replaced only once the new one is finished); otherwise ``compute()``, written to ``path`` first."""
    path = Path(path)
    if reuse(path):
        document = json.loads(path.read_text())
        if current is None or current(document):
            return document
    document = compute()
    write(path, document, indent)
    return document


def cached_timed(path: Path, compute: Callable[[], dict], indent: int | None = 1,
                 current: Callable[[dict], bool] | None = None) -> dict:
    """:func:`cached` of a run whose row gets its wall time (``wall_time`` [s]) and is printed when computed (its
    list values left out of the print); ``current`` as for :func:`cached`."""
    def timed() -> dict:
        start = time.perf_counter()
        row = compute()
        row["wall_time"] = time.perf_counter() - start
        print(Path(path).stem, {k: v for k, v in row.items() if not isinstance(v, (list, dict))}, flush=True)
        return row
    return cached(path, timed, indent, current)
