"""A run's provenance: the MCAP metadata records that make a recording understandable and re-runnable alone."""
from __future__ import annotations

import datetime
import json
import os
import subprocess
import sys

from quartercar_scenario.scenario import Scenario


def git_commit(path: str) -> str:
    """The commit of the checkout at path, with -dirty for uncommitted changes; "unknown" outside one."""
    try:
        out = subprocess.run(["git", "-C", path, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "-C", path, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else "unknown"
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"


def provenance(scenario: Scenario, parameters: dict[str, dict], domain_id: int, extra: dict | None = None) -> dict:
    """MCAP metadata records: enough to understand and re-run the file alone.

    parameters: every node's parameters as it reports them, by node name."""
    from quartercar_common import __version__

    root = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
    metadata = {
        "quartercar.scenario": {k: json.dumps(v) for k, v in scenario.describe().items()},
        "quartercar.version": {"version": __version__, "git_commit": git_commit(root),
                               "python": sys.version.split()[0],
                               "start_time": datetime.datetime.now(datetime.UTC).isoformat(),
                               "ros_domain_id": str(domain_id)},
    }
    for name, values in parameters.items():
        metadata[f"quartercar.parameters.{name}"] = {k: json.dumps(v) for k, v in values.items()}
    if scenario.road_from:
        # Step metrics need the source road's shape (height, start): carry its parameters over.
        from quartercar_recording.reader import read_recording
        road_from = read_recording(scenario.road_from)
        for warning in road_from.warnings:  # the replayed road comes from a damaged or incomplete file
            print(f"quartercar: warning: --road-from {scenario.road_from}: "
                  f"{warning.removeprefix(scenario.road_from + ': ')}", file=sys.stderr)
        source = road_from.metadata.get("quartercar.parameters.road", {})
        metadata["quartercar.road_source"] = {**source, "recording": json.dumps(os.path.abspath(
            scenario.road_from))}
    for name, record in (extra or {}).items():
        metadata[name] = {k: str(v) for k, v in record.items()}
    return metadata
