"""Numba kernels: plain functions on arrays and scalars (no I/O, no objects, no globals).

Kernels import nothing from mics_core outside this package; drivers in the concept modules unpack
the frozen dataclasses and call them. All are ``@numba.njit(cache=True)``.

Cache guard. Numba decides whether a cached function is stale from its *own* source file only: a
kernel that calls a kernel of another file keeps its old machine code when only the callee's file
changes (numba documentation on ``cache=True``; numba/numba#1833). The kernels here call across
files (the C-HSMAC loop calls the multigrid kernels, for instance), so on import this package hashes
every kernel source file and, when the hash differs from the one recorded beside the cache, removes
this package's numba cache files before any kernel is loaded. The cost is one hash of a few hundred
kilobytes per process. Only the default cache location (``__pycache__`` beside the sources) is
guarded; with ``NUMBA_CACHE_DIR`` set, clear that directory after changing kernels.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _guard_numba_cache(here: Path) -> None:
    """Remove the numba cache files of the package in ``here`` if its sources changed."""
    digest = hashlib.sha256()
    for source in sorted(here.glob("*.py")):
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    stamp_value = digest.hexdigest()
    cache = here / "__pycache__"
    stamp = cache / "mics_kernels.sources.sha256"
    try:
        if stamp.read_text().strip() == stamp_value:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for pattern in ("*.nbi", "*.nbc"):
            for stale in cache.glob(pattern):
                try:
                    stale.unlink()
                except FileNotFoundError:
                    pass
        temporary = cache / f".{stamp.name}.{os.getpid()}.tmp"
        temporary.write_text(stamp_value + "\n")
        os.replace(temporary, stamp)
    except OSError:
        # read-only installation: numba then caches elsewhere (or not at all); nothing to guard here
        pass


_guard_numba_cache(Path(__file__).resolve().parent)
