"""Baseline solvers that do not use CP-SAT (exhaustive enumeration, heuristics)."""
