"""Shared fixtures. Real data come through lfgraph.testing.shared_data (skips when absent)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
