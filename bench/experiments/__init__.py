"""Experiments that reproduce the thesis figures and tables (one module each, ``python -m bench.experiments.NAME``)."""
