"""node_logs.routed: every line to the run's file, to stderr the lines at the level asked for and every line
that is not rcutils'."""
import os

from quartercar_scenario import node_logs

INFO = b"[INFO] [1798176000.123456789] [plant]: lockstep: 200 steps of 1 ms\n"
WARN = b"[WARN] [1798176000.223456789] [plant]: step 7 started 3 ms late\n"
DEBUG = b"[DEBUG] [1798176000.323456789] [road]: sample\n"
OTHER = b"Traceback (most recent call last):\n"


def test_info_lines_stay_in_the_file_warnings_and_other_lines_are_shown_in_order(tmp_path, capfd):
    path = tmp_path / "nodes.log"
    with node_logs.routed(str(path), 30):  # warn
        os.write(2, INFO + WARN)
        os.write(2, DEBUG + OTHER + b"no newline yet")
    assert capfd.readouterr().err == (WARN + OTHER + b"no newline yet").decode()
    assert path.read_bytes() == INFO + WARN + DEBUG + OTHER + b"no newline yet"
    os.write(2, INFO)  # after the run: stderr is stderr again
    assert capfd.readouterr().err == INFO.decode()


def test_at_info_every_line_is_shown():
    assert node_logs.shown(INFO.rstrip(), 20) and not node_logs.shown(DEBUG.rstrip(), 20)
    assert not node_logs.shown(INFO.rstrip(), 30) and node_logs.shown(b"[INFO] without a stamp", 50)
