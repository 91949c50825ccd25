"""The benchmark scripts; each runs alone (``python bench/NAME.py`` in a checkout, ``python -m
wavecouple.bench.NAME`` from an install) and says in its docstring what it measures."""
