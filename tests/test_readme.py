"""The README's quickstart shows what `quartercar simulate` prints today (the offline engine gives the node run's
figures, so the lines are compared but for the wall time)."""
import pathlib
import re
import subprocess

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
COMMAND = "quartercar simulate --profile step --controller pid --duration 5"


def _metric_lines(text: str) -> list[str]:
    """The indented metric lines after `recording:` (a processes run also says its ROS domain among them)."""
    lines = [line for line in text[text.index("recording: "):].splitlines()[1:] if line.startswith("  ")]
    shown = lines[:next(i for i, line in enumerate(lines) if line.startswith("  (")) + 1]
    return [re.sub(r"^(  wall_time_s +).*", r"\1-", line) for line in shown]


def test_the_quickstart_output_is_what_simulate_prints(tmp_path):
    readme = README.read_text()
    block = readme[readme.index(f"$ time {COMMAND}\n"):]
    printed = subprocess.run([*COMMAND.split(), "--engine", "offline", "--output", str(tmp_path / "run.mcap")],
                             capture_output=True, text=True, timeout=120, check=True)
    assert _metric_lines(block) == _metric_lines(printed.stdout)
