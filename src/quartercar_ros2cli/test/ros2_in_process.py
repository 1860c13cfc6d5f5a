"""`ros2 ARGS` (or another console script's command) run in the test's own process: its main with its output
captured, shaped like subprocess.run's result. A `ros2` subprocess spends most of its CPU time starting the
interpreter and importing rclpy; the verbs do the same in process (each command has its own context and node, as in
its own process). Not for a command that replaces its process (os.exec*: `ros2 run`, `ros2 bag play`, unless its
parser refuses the arguments first). The console script itself runs as a subprocess in the tests that start
commands in the background."""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile

from quartercar_ros2cli.main import main


@contextlib.contextmanager
def _descriptor_captured(fd: int):
    """What is written to file descriptor fd meanwhile (the C libraries' logging, e.g. rcutils'), as a list."""
    written: list[str] = []
    with tempfile.TemporaryFile("w+b") as capture:
        saved = os.dup(fd)
        os.dup2(capture.fileno(), fd)
        try:
            yield written
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            capture.seek(0)
            written.append(capture.read().decode(errors="replace"))


def ros2_in_process(*args: str) -> subprocess.CompletedProcess:
    """`ros2 *args` in this process: its exit code, stdout and stderr (Python's and the file descriptors')."""
    return in_process(main, "ros2", *args)


def in_process(command_main, program: str, *args: str) -> subprocess.CompletedProcess:
    """`program *args` as command_main(args), the console script's function, in this process."""
    out, err = io.StringIO(), io.StringIO()
    environ = dict(os.environ)
    try:
        with _descriptor_captured(1) as fd_out, _descriptor_captured(2) as fd_err:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = command_main(list(args))
                except SystemExit as exit_:  # argparse's usage errors
                    code = exit_.code
            sys.stdout.flush()
            sys.stderr.flush()
    finally:  # the commands set discovery defaults in os.environ, as each entry point does in its own process
        os.environ.clear()
        os.environ.update(environ)
    return subprocess.CompletedProcess([program, *args], code or 0, out.getvalue() + "".join(fd_out),
                                       err.getvalue() + "".join(fd_err))
