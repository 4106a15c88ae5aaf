"""Experiments that reproduce the thesis figures and tables.

One module each: ``python -m bench.experiments.NAME [--quick]``.
"""
