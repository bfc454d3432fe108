"""The numba cache guard of mics_core.kernels: a changed kernel source clears the package's cache."""

from pathlib import Path

import mics_core.kernels as kernels


def test_import_records_the_hash_of_the_kernel_sources():
    stamp = Path(kernels.__file__).resolve().parent / "__pycache__" / "mics_kernels.sources.sha256"
    assert len(stamp.read_text().strip()) == 64


def test_a_changed_source_clears_stale_cache_files_and_unchanged_sources_keep_them(tmp_path):
    (tmp_path / "a.py").write_text("def f():\n    return 1\n")
    (tmp_path / "b.py").write_text("def g():\n    return 2\n")
    kernels._guard_numba_cache(tmp_path)
    cache = tmp_path / "__pycache__"
    compiled = [cache / "a.f-1.py311.nbi", cache / "a.f-1.py311.1.nbc"]
    for path in compiled:
        path.write_text("machine code")
    kernels._guard_numba_cache(tmp_path)  # nothing changed
    assert all(path.exists() for path in compiled)
    (tmp_path / "b.py").write_text("def g():\n    return 3\n")  # a callee's file changes
    kernels._guard_numba_cache(tmp_path)
    assert not any(path.exists() for path in compiled)
