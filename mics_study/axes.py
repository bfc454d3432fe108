"""Canonical values and the combination of sweep axes — pure functions on plain data.

Kept apart from :mod:`mics_study.spec` and :mod:`mics_study.sweep` so that the spec's checks (duplicate
values, counts) and the sweep's expansion share one definition without importing each other. The sweep
argument is anything with ``mode`` ('product' | 'zip') and ``axes`` (items with ``path``, ``values``,
``group``), i.e. a :class:`mics_study.spec.SweepSpec`.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

FLOAT_DIGITS = 12
"""Significant digits kept when canonicalising floats for the case id."""


def canonical_number(value: float) -> float:
    """Round to FLOAT_DIGITS significant digits; −0.0 → 0.0. Non-finite floats are rejected."""
    if not math.isfinite(value):
        raise ValueError(f"non-finite number {value!r} in a case")
    rounded = float(format(value, f".{FLOAT_DIGITS}g"))
    return 0.0 if rounded == 0.0 else rounded


def canonicalise(value: Any) -> Any:
    """Recursively canonicalise a JSON-compatible value (floats rounded, keys as strings)."""
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return canonical_number(value)
    if isinstance(value, dict):
        return {str(key): canonicalise(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonicalise(item) for item in value]
    raise TypeError(f"cannot canonicalise {type(value).__name__}")


def axis_blocks(sweep: Any) -> list[tuple[str | None, list[int]]]:
    """Axis indices zipped together: one block for 'zip' mode; otherwise one per group label and
    one per ungrouped axis, in order of first appearance."""
    if sweep.mode == "zip":
        return [(None, list(range(len(sweep.axes))))] if sweep.axes else []
    blocks: list[tuple[str | None, list[int]]] = []
    labels: dict[str, int] = {}
    for index, axis in enumerate(sweep.axes):
        if axis.group is None:
            blocks.append((None, [index]))
        elif axis.group in labels:
            blocks[labels[axis.group]][1].append(index)
        else:
            labels[axis.group] = len(blocks)
            blocks.append((axis.group, [index]))
    return blocks


def combine_axes(sweep: Any) -> list[dict[str, Any]]:
    """Assignments {path: value} of the sweep: a product over blocks of zipped axes (axis order kept)."""
    if not sweep.axes:
        return [{}]
    block_rows = []
    for _, block in axis_blocks(sweep):
        block_rows.append([{sweep.axes[i].path: value for i, value in zip(block, row)}
                           for row in zip(*(sweep.axes[i].values for i in block))])
    order = [axis.path for axis in sweep.axes]
    assignments = []
    for combination in itertools.product(*block_rows):
        merged: dict[str, Any] = {}
        for part in combination:
            merged.update(part)
        assignments.append({path: merged[path] for path in order})
    return assignments


