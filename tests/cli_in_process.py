"""`quartercar ARGS` through the command's main() in the test's process, for input refused before any process
starts and for runs whose engine starts none of its own: no interpreter start-up and imports each time."""
import contextlib
import subprocess
import tempfile


def main_captured(*args) -> subprocess.CompletedProcess:
    """main(ARGS), its exit code (argparse's SystemExit too) and its output, taken in files (the inprocess engine
    asks its streams for their file descriptors), as the console script's would be."""
    from quartercar_cli.main import main

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as exit_:
                code = exit_.code
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(["quartercar", *args], code, out.read(), err.read())
