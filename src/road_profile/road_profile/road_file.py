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

import numpy as np

FILE = "file"
AXES = ("time", "distance")
MAX_BYTES = 64 * 2**20
MAX_ROWS = 1_000_000


class RoadFileError(ValueError):
    """A road file cannot be used; the message is `path[:line]: what is wrong`."""


def read_road_file(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(first column, height) as arrays, the first column shifted to start at 0."""
    try:
        with open(path, encoding="utf-8") as stream:
            too_big = os.fstat(stream.fileno()).st_size > MAX_BYTES   # a pipe's size is 0: its read is bounded
            text = "" if too_big else stream.read(MAX_BYTES + 1)
            if too_big or len(text) > MAX_BYTES:
                raise RoadFileError(f"{path}: over the {MAX_BYTES // 2**20} MiB a road file may have "
                                    f"(at most {MAX_ROWS:,} rows)")
            lines = text.split("\n")
    except OSError as error:
        raise RoadFileError(f"{path}: cannot read road file: {error.strerror}") from None
    except UnicodeDecodeError:
        raise RoadFileError(f"{path}: not a text file") from None
    rows: list[tuple[float, float]] = []
    seen_content = False
    for number, raw in enumerate(lines, start=1):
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
        if rows and values[0] <= rows[-1][0]:
            raise RoadFileError(f"{path}:{number}: the first column must increase ({rows[-1][0]!r} then "
                                f"{values[0]!r})")
        if len(rows) == MAX_ROWS:
            raise RoadFileError(f"{path}:{number}: more than {MAX_ROWS:,} data rows, the most a road file may have")
        rows.append(values)
    if len(rows) < 2:
        raise RoadFileError(f"{path}: needs at least 2 data rows, found {len(rows)}")
    table = np.array(rows)
    return table[:, 0] - table[0, 0], table[:, 1]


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
