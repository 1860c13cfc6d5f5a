"""What a person sees: an inprocess run from Python writes nothing unless asked (verbose=True), and a sweep's
progress bar is not mixed with the nodes' info lines."""
import os
import subprocess
import sys

SCRIPT = """
import sys
import quartercar
quartercar.simulate(engine="inprocess", duration=0.2, output=sys.argv[1])
sys.stderr.write("--- verbose\\n")
quartercar.simulate(engine="inprocess", duration=0.2, verbose=True)
"""

STUDY = """
name: quiet
profile: step
controllers: [pid]
duration: 0.2
grid:
  suspension_stiffness: [18000.0]
plot: {x: suspension_stiffness, metrics: [peak_body_displacement_m]}
"""


def test_composed_simulate_writes_nothing_and_verbose_shows_the_nodes_info_lines(tmp_path):
    output = tmp_path / "quiet.mcap"
    result = subprocess.run([sys.executable, "-c", SCRIPT, str(output)], capture_output=True, text=True, timeout=120)
    quiet, _, verbose = result.stderr.partition("--- verbose\n")
    assert result.stdout == ""
    assert quiet == ""
    assert result.returncode == 0, result.stderr[-2000:]
    assert "[INFO]" in verbose and "[plant]: lockstep: 200 steps of 1 ms" in verbose
    # The quiet run's lines are in its log folder, as a run of node processes keeps them.
    logged = (tmp_path / "quiet.logs" / "nodes.log").read_text()
    assert "[plant]: lockstep: 200 steps of 1 ms" in logged and "[road]: lockstep step road:" in logged


def test_a_sweep_shows_no_node_info_lines(tmp_path):
    study = tmp_path / "quiet.yaml"
    study.write_text(STUDY)
    result = subprocess.run(["quartercar", "sweep", str(study), "--workers", "1", "--runs-dir", str(tmp_path / "runs"),
                             "--report-dir", str(tmp_path / "report"), "--record"],  # node runs, with their logs
                            capture_output=True, text=True, timeout=180, env={**os.environ, "COLUMNS": "120"})
    assert result.returncode == 0, result.stderr[-2000:]
    assert "1 runs in" in result.stdout
    assert [line for line in result.stderr.splitlines() if "[INFO]" in line] == []
    [log] = (tmp_path / "runs").glob("*.logs/nodes.log")  # the run's lines, beside its recording
    assert "[plant]: lockstep: 200 steps of 1 ms" in log.read_text()
