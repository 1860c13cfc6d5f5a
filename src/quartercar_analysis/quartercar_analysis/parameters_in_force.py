"""The plant's parameters in force at each sample of a run (no ROS imports).

A run starts with the parameters its provenance records; each live change the recorder wrote (a JSON line of
PARAMETER_CHANGES: node, name, value, stamp_s on the changing node's clock) holds from the sample at whose time the
plant took it. The plant's node clock is the wall clock in both modes (it drives /clock, it does not follow it), so
a change is placed by the DDS publish times (source timestamps, the same clock) of what the plant published:
- lockstep: its sim time was that of the last /clock it had published (the clock of step k+1 goes out just before
  step k is integrated, and the plant serves parameters while it waits for step k's answers and between steps), so
  the change holds from the sample stamped with that time on: the first step it integrates;
- realtime (no /clock): from the first sample published after it (step k is integrated after the wait for its
  deadline, where the plant serves parameters, and published at once);
- a plant on sim time stamps its changes like its steps: from the first sample stamped at or after it.
A stamp on none of these clocks cannot be placed: it is reported, not guessed.
"""
from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from quartercar_common import contract

PARAMETER_CHANGES = contract.PARAMETER_CHANGES
PLANT_NODE = "plant"
# A change at most this long before the first sample or after the last is still placed on the run (made while
# the nodes were being started, or as the run ended); it is then in force from the first sample, or from none.
PLACEMENT_SLACK_S = 60.0


@dataclass(frozen=True)
class Change:
    """One live change: the node's clock at it (s), the parameter's name and its new value."""

    stamp_s: float
    name: str
    value: object


def node_changes(lines: Iterable[str], node: str = PLANT_NODE) -> list[Change]:
    """The changes made on `node` (its name without namespace), in the order they were recorded."""
    out = []
    for line in lines:
        record = json.loads(line)
        if str(record.get("node", "")).rsplit("/", 1)[-1] == node:
            out.append(Change(float(record["stamp_s"]), str(record["name"]), record["value"]))
    return out


def _placed_on(times_s: np.ndarray, stamp_s: float, side: str) -> int | None:
    if times_s.size == 0 or not np.all(np.isfinite(times_s)) or np.any(np.diff(times_s) < 0):
        return None
    if not times_s[0] - PLACEMENT_SLACK_S <= stamp_s <= times_s[-1] + PLACEMENT_SLACK_S:
        return None
    return int(np.searchsorted(times_s, stamp_s, side=side))


def _known(publish_s) -> np.ndarray | None:
    publish_s = np.asarray(publish_s, dtype=float)
    return publish_s if publish_s.size and bool(np.all(publish_s > 0)) else None


def first_sample_in_force(stamp_s: float, sample_stamp_s, publish_s, clock_s=(), clock_publish_s=()) -> int | None:
    """The index of the first sample under a change made at `stamp_s` (see the module's docstring), len(samples)
    if none is, None if the stamp is on none of the samples' clocks.

    sample_stamp_s, publish_s: each sample's stamp and publish time (s; publish 0 where unknown); clock_s,
    clock_publish_s: each recorded /clock's time and publish time (s), empty without a /clock.
    """
    sample_stamp_s = np.asarray(sample_stamp_s, dtype=float)
    clock_publish = _known(clock_publish_s)
    if clock_publish is not None and len(clock_s) == clock_publish.size:
        last = _placed_on(clock_publish, stamp_s, "right")
        if last is not None:
            sim_s = np.asarray(clock_s, dtype=float)[last - 1] if last else -np.inf
            return int(np.searchsorted(sample_stamp_s, sim_s - 1e-10, side="left"))  # stamps are whole ns
    publish = _known(publish_s)
    placed = _placed_on(publish, stamp_s, "right") if publish is not None else None
    return placed if placed is not None else _placed_on(sample_stamp_s, stamp_s, "left")


def parameter_timeline(start, placed: Sequence[tuple[int, str, object]]) -> list[tuple[int, object]]:
    """Piecewise-constant parameters: [(first sample index, settings in force from it)], from index 0 with `start`.

    start: a Settings object (QuarterCarParameters); placed: (first sample index, name, value) per change, in the
    order made. Raises the settings' error for a value they refuse.
    """
    segments = [(0, start)]
    for index, name, value in sorted(placed, key=lambda change: change[0]):  # stable: same index, order made
        first, current = segments[-1]
        updated = current.replace(**{name: value})
        if index <= first:
            segments[-1] = (first, updated)
        else:
            segments.append((index, updated))
    return segments


def per_sample(segments: Sequence[tuple[int, object]], samples: int, attribute: str) -> np.ndarray:
    """The value of `attribute` (a field or property of the settings) in force at each of `samples` samples."""
    out = np.empty(samples)
    bounds = [first for first, _ in segments[1:]] + [samples]
    for (first, settings), end in zip(segments, bounds):
        out[min(first, samples):min(end, samples)] = getattr(settings, attribute)
    return out
