"""Ctrl-C on `quartercar simulate`: it stops the nodes and says where the recording is and what it holds."""
import os
import queue
import re
import select
import signal
import subprocess
import threading
import time

from mcap.reader import make_reader

DURATION_S, TIME_STEP_S = 60.0, 1e-3


def lines_of(stream) -> queue.Queue:
    """The stream's lines as they come (a reader thread: select() would not see lines the text layer buffered)."""
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in stream], daemon=True).start()
    return lines


def joint_state_count(path) -> int:
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    return counts["/plant/joint_states"]


def test_ctrl_c_says_where_the_recording_is_and_how_much_of_the_run_it_holds(tmp_path):
    output = tmp_path / "cut.mcap"
    process = subprocess.Popen(["quartercar", "simulate", "--duration", str(DURATION_S), "--output", str(output)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        stdout, line = lines_of(process.stdout), ""
        while not line.startswith("recording: "):
            line = stdout.get(timeout=max(0.0, deadline - time.monotonic()))
        assert line.strip() == f"recording: {output}"
        # Stepping has begun once the recorder's first chunk is on disk (the file grows past its header and the
        # run's metadata records).
        deadline = time.monotonic() + 120
        while (not output.exists() or output.stat().st_size < 64 * 1024) and time.monotonic() < deadline:
            select.select([], [], [], 0.05)
        process.send_signal(signal.SIGINT)
        stderr = process.stderr.read()  # until simulate exits
        process.wait(60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130
    last = stderr.strip().splitlines()[-1]
    match = re.fullmatch(rf"quartercar: interrupted: the recording {re.escape(str(output))} is closed but incomplete: "
                         r"(\d+) of 60000 steps \(([0-9.]+) of 60 s\)", last)
    assert match, stderr[-2000:]
    steps = int(match.group(1))
    assert steps < 60000 and steps == joint_state_count(output)
    assert float(match.group(2)) == round(steps * TIME_STEP_S, 3)
    assert os.path.getsize(output) > 0
