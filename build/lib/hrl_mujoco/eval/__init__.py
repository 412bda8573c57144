"""Evaluation, pure: metrics, smoothness, statistics, Table I and sweep reports, plots, video.

Like controllers/, this package takes arrays, records and dicts and returns numbers, strings,
figures or files; it imports nothing from the simulation (hrl_mujoco). The runs that produce
the records (rollouts, evaluations, the Table I grid, sweeps) live in hrl_mujoco.
"""
