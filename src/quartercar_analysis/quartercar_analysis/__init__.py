"""Metrics, loop characteristics and reports for quartercar runs (no ROS imports)."""
