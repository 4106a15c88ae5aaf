"""Benchmarks of the tasking library (run as ``python -m bench.<name>``)."""
