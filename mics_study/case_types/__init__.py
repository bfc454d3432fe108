"""One module per case type; each defines ``CASE_TYPE``, registered in :mod:`mics_study.registry`."""
