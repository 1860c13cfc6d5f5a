"""A run whose recording's disk fills up says so, with the path: `quartercar simulate` on a 256 KiB tmpfs.

Mounting needs root (CI runs as root); elsewhere the test is skipped. The recorder's log is on the same full
disk, so what reaches the user comes from the recorder's exit code."""
import os
import subprocess

import pytest


@pytest.fixture
def small_disk(tmp_path):
    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount_point)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {mounted.stderr.strip()}")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


def test_a_run_on_a_full_disk_says_no_space_left_on_the_recording(small_disk):
    output = small_disk / "run.mcap"
    result = subprocess.run(["quartercar", "simulate", "--duration", "3", "--output", str(output)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert f"no space left on {output}" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


def test_a_full_file_system_is_told_from_free_space_whatever_the_exit_code(small_disk, tmp_path):
    """A recorder ended by the runner's SIGINT while it was failing exits -2, not 28: the free space still tells."""
    from quartercar_scenario.processes import _no_space_left

    filler = small_disk / "filler"
    with open(filler, "wb") as stream:
        try:
            while True:
                stream.write(b"\0" * 65536)
        except OSError:
            pass
    assert _no_space_left(str(small_disk / "run.mcap"))
    assert not _no_space_left(str(tmp_path / "run.mcap"))
