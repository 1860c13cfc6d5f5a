"""The log lines of nodes composed in this process (InProcessRunner): every line to the run's log file, and to
this process's stderr only those at the level asked for or above, so that a notebook or a sweep's progress bar
shows the nodes' warnings and errors, not their info lines.

rcutils writes a node's lines to file descriptor 2 itself (C stdio), and a level set by logger name decides
for its every output at once, so the lines are split after it: while a run is composed, fd 2 is a pipe that a
thread reads line by line. A line in rcutils' format (``[INFO] [1798...] [plant]: ...``) below the level goes to
the file only; any other line (a warning, Python's own stderr, a traceback) goes to both, in order.
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import threading

# rcutils' severity names as its default format prints them, and their rclpy LoggingSeverity values
SEVERITIES = {b"DEBUG": 10, b"INFO": 20, b"WARN": 30, b"ERROR": 40, b"FATAL": 50}
RCUTILS_LINE = re.compile(rb"^\[(DEBUG|INFO|WARN|ERROR|FATAL)\] \[[0-9.]+\] \[")
READ_CHUNK = 65536


def shown(line: bytes, threshold: int) -> bool:
    """Whether a line reaches stderr: an rcutils line at threshold or above, or any line not of rcutils."""
    match = RCUTILS_LINE.match(line)
    return match is None or SEVERITIES[match.group(1)] >= threshold


def _write_all(fd: int, data: bytes) -> None:
    while data:
        data = data[os.write(fd, data):]


def _pump(read_fd: int, stderr_fd: int, path: str, threshold: int) -> None:
    """Until EOF: each line to the file, and to stderr_fd if shown(). Never stops reading early: a writer to a
    full pipe would block."""
    pending = b""
    with open(path, "ab") as log:
        while chunk := os.read(read_fd, READ_CHUNK):
            lines = (pending + chunk).split(b"\n")
            pending = lines.pop()
            for line in lines:
                try:
                    log.write(line + b"\n")
                except OSError:
                    pass  # a full disk loses the file's copy, not the user's
                if shown(line, threshold):
                    _write_all(stderr_fd, line + b"\n")
            log.flush()
        if pending:  # a last line without its newline
            log.write(pending)
            _write_all(stderr_fd, pending)


def _flush_stderr() -> None:
    if sys.stderr is not None:  # None: no console (pythonw)
        sys.stderr.flush()


@contextlib.contextmanager
def routed(path: str, threshold: int):
    """While open, this process's fd 2 is split as the module says; path: the log file (appended to). A process
    without an fd 2 (closed) is left as it is."""
    _flush_stderr()
    try:
        stderr_fd = os.dup(2)
    except OSError:
        yield
        return
    read_fd, write_fd = os.pipe()
    os.dup2(write_fd, 2)
    os.close(write_fd)
    pump = threading.Thread(target=_pump, args=(read_fd, stderr_fd, path, threshold), name="node-logs", daemon=True)
    pump.start()
    try:
        yield
    finally:
        _flush_stderr()
        os.dup2(stderr_fd, 2)  # closes the pipe's last write end: the pump reads to EOF
        pump.join(10.0)
        os.close(read_fd)
        os.close(stderr_fd)
