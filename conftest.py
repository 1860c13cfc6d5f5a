"""Settings for every test of the repository (tests/ and src/*/test)."""
import shutil
import signal
import subprocess


def pytest_configure(config):
    # Started in the background by a non-interactive shell, pytest inherits SIGINT ignored, and so would
    # every node and `ros2` command a test starts: the tests that press Ctrl-C need it delivered.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # Fast DDS keeps each shared-memory port, with its settings, in /dev/shm, and a new participant reuses a
    # port that a dead one left, and ports left by runs with another profile break later tests.
    # Fast DDS's own cleaner removes those whose lock file no live process holds (not every one).
    fastdds = shutil.which("fastdds")
    if fastdds:
        subprocess.run([fastdds, "shm", "clean"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=60, check=False)
