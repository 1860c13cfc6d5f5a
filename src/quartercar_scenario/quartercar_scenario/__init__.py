"""Scenarios and how they run: scenario and study files, the runner, the composed container, offline runs,
domain leases and the CPU layout. The command line (quartercar_cli) and bench import this package."""
