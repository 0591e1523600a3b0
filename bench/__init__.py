"""Benchmarks (``make bench``): rfggd vs cvxpylayers and plain cvxpy + Clarabel, one process."""
