"""The parts of bench/python_access.py: the datasets, the contenders, the timing, the report.

Run through bench/python_access.py (or `make bench-python`), which puts bench/ on sys.path.
"""
