"""The road of an earlier run, replayed sample by sample (`quartercar simulate --road-from RUN.mcap`; no ROS)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quartercar_common import contract
from quartercar_common.settings import Settings, setting
from road_profile.roads import ProfileError


class TabulatedRoad:
    """A road given as samples (time, height), linear in between: the plant's own first-order hold,
    so replaying a recorded road at the same time step reproduces it exactly. Held outside the table."""

    def __init__(self, time_s, height_m):
        time_s, height_m = np.asarray(time_s, dtype=float), np.asarray(height_m, dtype=float)
        if time_s.ndim != 1 or time_s.shape != height_m.shape or time_s.size == 0:
            raise ProfileError("a tabulated road needs matching, non-empty time and height columns")
        if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(height_m))):
            raise ProfileError("a tabulated road must be finite")
        if np.any(np.diff(time_s) <= 0):
            raise ProfileError("a tabulated road's times must increase")
        self.time_s, self.height_m = time_s, height_m

    def height(self, time):
        y = np.interp(time, self.time_s, self.height_m)
        return float(y) if np.ndim(y) == 0 else y


def load_recorded_road(path: str) -> TabulatedRoad:
    """The road an earlier run drove over: its stamped road samples (or, failing those, what the plant used)."""
    from quartercar_recording.reader import read_recording  # noqa: PLC0415 - only this road needs it

    if not path:
        raise ProfileError("profile 'recorded' needs the parameter recording:=RUN.mcap")
    try:
        rec = read_recording(path)
    except (OSError, ValueError) as error:
        raise ProfileError(f"cannot read the road of {path}: {error}") from None
    for topic in (contract.ROAD_SAMPLE, contract.PLANT_ROAD):
        columns = rec.topics.get(topic)
        if columns is not None and len(columns["stamp_s"]):
            # Each time once: the road answers a repeated first clock with its first two samples again.
            stamps, first = np.unique(columns["stamp_s"], return_index=True)
            return TabulatedRoad(stamps - stamps[0], columns["position"][first, 0])  # realtime stamps: wall time
    raise ProfileError(f"{path} has no {contract.ROAD_SAMPLE} or {contract.PLANT_ROAD} messages")


@dataclass(frozen=True)
class RecordedParameters(Settings):
    error = ProfileError
    recording: str = setting("", "", "the MCAP file whose road is replayed", read_only=True)


class RecordedRoad:
    """The road of an earlier run's recording, as its road node sent it."""

    Parameters = RecordedParameters

    def __init__(self, parameters: RecordedParameters):
        self.parameters = parameters
        self.table = load_recorded_road(parameters.recording)

    def height(self, t):
        return np.asarray(self.table.height(np.asarray(t, dtype=float)), dtype=float)
