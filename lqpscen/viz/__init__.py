"""Outputs derived from a trace: PNG plots (matplotlib, Agg) and rerun recordings."""
