"""Benchmarks: `make bench` (or `scripts/isac-env python -m bench [NAME ...]`) prints one table."""
