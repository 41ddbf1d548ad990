"""Shared pytest configuration of the three test tiers (core, graph, bags)."""

from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
# Test helpers (tests/support) importable as `support`.
sys.path.insert(0, str(Path(__file__).resolve().parent))

from support.ros import ros_sandbox  # noqa: E402,F401  (fixture for graph and bag tiers)
