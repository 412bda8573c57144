"""Evaluation: episode metrics, evaluation runs (and later videos and tables)."""
