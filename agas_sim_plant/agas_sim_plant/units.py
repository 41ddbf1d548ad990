"""Unit constants the cores share, defined once (agas_sim_plant is the bottom of the cores)."""

FT_TO_M = 0.3048
"""One international foot in metres (exact): the paper's feet are quoted, then converted."""

NS_PER_S = 1_000_000_000
"""Nanoseconds per second: stamps are integer nanoseconds (``t_k = k * period_ns``)."""
