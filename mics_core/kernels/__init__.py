"""Numba kernels: plain functions on arrays and scalars (no I/O, no objects, no globals).

Kernels import nothing from mics_core; drivers in the concept modules unpack the frozen
dataclasses and call them.
"""
