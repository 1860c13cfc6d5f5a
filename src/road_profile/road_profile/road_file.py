"""A road read from a CSV file of (time, height) or (distance, height) rows (no ROS imports).

Format: two comma-separated numbers per row, the first column increasing; an optional header
as the first row, blank lines and `#` comments are skipped. Heights are in m, the first column in
s (axis `time`) or m (axis `distance`), counted from the first row. Every problem is one line
naming the file and, where there is one, the line.

A file is bounded before it is parsed: at most MAX_BYTES bytes and MAX_ROWS data rows (a road of a
million samples is over 16 minutes at 1 kHz); a larger one is refused with one line, in bounded memory.
"""
from __future__ import annotations

import functools
import math
import os
from array import array
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import Settings, setting
from road_profile.iso8608 import vehicle_speed
from road_profile.roads import ProfileError

AXES = ("time", "distance")
MAX_BYTES = 64 * 2**20
MAX_ROWS = 1_000_000


class RoadFileError(ProfileError):
    """A road file cannot be used; the message is `path[:line]: what is wrong`."""


def read_road_file(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(first column, height) as arrays, the first column shifted to start at 0."""
    try:
        with open(path, encoding="utf-8") as stream:
            if os.fstat(stream.fileno()).st_size > MAX_BYTES:
                raise RoadFileError(_too_big(path))
            first, height = _rows(path, stream)
    except OSError as error:
        raise RoadFileError(f"{path}: cannot read road file: {error.strerror}") from None
    except UnicodeDecodeError:
        raise RoadFileError(f"{path}: not a text file") from None
    if len(first) < 2:
        raise RoadFileError(f"{path}: needs at least 2 data rows, found {len(first)}")
    abscissa = np.frombuffer(first, dtype=float)
    return abscissa - abscissa[0], np.frombuffer(height, dtype=float).copy()


def _too_big(path: str) -> str:
    return f"{path}: over the {MAX_BYTES:,} bytes a road file may have (and at most {MAX_ROWS:,} rows)"


def _rows(path: str, stream) -> tuple[array, array]:
    """The data rows of the open file, line by line (a pipe's size is unknown: the bytes are counted too)."""
    first, height = array("d"), array("d")
    seen_content = False
    read = 0
    for number, raw in enumerate(stream, start=1):
        read += len(raw)
        if read > MAX_BYTES:
            raise RoadFileError(_too_big(path))
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [cell.strip() for cell in line.split(",")]
        first_content, seen_content = not seen_content, True
        if len(cells) != 2:
            raise RoadFileError(f"{path}:{number}: expected 2 comma-separated columns, got {len(cells)}: "
                                f"{line[:60]!r}")
        try:
            values = (float(cells[0]), float(cells[1]))
        except ValueError:
            if first_content:
                continue  # a header
            raise RoadFileError(f"{path}:{number}: not a number: {line[:60]!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise RoadFileError(f"{path}:{number}: values must be finite: {line[:60]!r}")
        if first and values[0] <= first[-1]:
            raise RoadFileError(f"{path}:{number}: the first column must increase ({first[-1]!r} then "
                                f"{values[0]!r})")
        if len(first) == MAX_ROWS:
            raise RoadFileError(f"{path}:{number}: more than {MAX_ROWS:,} data rows, the most a road file may have")
        first.append(values[0])
        height.append(values[1])
    return first, height


class RoadFile:
    """The file's road, linear between rows and held after the last one."""

    def __init__(self, path: str):
        self.path = path
        self.abscissa, self.height_m = read_road_file(path)

    def height(self, abscissa):
        y = np.interp(abscissa, self.abscissa, self.height_m)
        return float(y) if np.ndim(y) == 0 else y


@functools.lru_cache(maxsize=8)
def _cached(path: str, _mtime_ns: int, _size: int) -> RoadFile:
    return RoadFile(path)


def road_file(path: str) -> RoadFile:
    """The parsed file, read again only when it changes on disk."""
    if not path:
        raise RoadFileError("profile 'file' needs the parameter road_file:=ROAD.csv")
    try:
        status = os.stat(path)
    except OSError as error:
        raise RoadFileError(f"{path}: cannot read road file: {error.strerror}") from None
    return _cached(path, status.st_mtime_ns, status.st_size)


@dataclass(frozen=True)
class FileRoadParameters(Settings):
    error = ProfileError
    road_file: str = setting("", "", "CSV of (time or distance, height) rows")
    road_file_axis: str = setting("time", "", "the first column is time (s) or distance (m)", choices=AXES)
    start_time: float = setting(0.5, "s", "when the file's first row is reached (0 before it)", minimum=0.0)
    vehicle_speed: float = vehicle_speed()


class FileRoad:
    """A road read from a CSV file, linear between rows, held after the last."""

    Parameters = FileRoadParameters

    def __init__(self, parameters: FileRoadParameters):
        self.parameters = parameters
        self.surface = road_file(parameters.road_file)  # read now: a bad file fails at start-up

    def height(self, t):
        """0 before start_time, then the file along time or distance (vehicle_speed (t - start_time))."""
        p = self.parameters
        t = np.asarray(t, dtype=float) - p.start_time
        along = np.maximum(t, 0.0)
        heights = self.surface.height(along if p.road_file_axis == "time" else p.vehicle_speed * along)
        return np.where(t >= 0.0, heights, 0.0)
