"""`import quartercar`: the engines give the same numbers, a recording loads back to the same Run, and the
examples run."""
import json
import os
import runpy
import sys

import numpy as np
import pytest
from cli_in_process import main_captured

import quartercar

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TIMINGS = {"wall_time_s", "steps_per_s", "answer_wait_p50_us", "answer_wait_p99_us",
           "recorded_fraction",  # the recording's bookkeeping: per topic only where a recorder counted
           "controller_compute_p50_us", "controller_compute_p99_us"}
SIGNALS = ("t", "body", "wheel", "road", "force")


def same_numbers(a: quartercar.Run, b: quartercar.Run) -> None:
    assert set(a.metrics) == set(b.metrics)
    differ = {k: (a.metrics[k], b.metrics[k]) for k in a.metrics
              if k not in TIMINGS | {"recording"} and a.metrics[k] != pytest.approx(b.metrics[k], abs=1e-9)}
    assert not differ
    for name in SIGNALS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9, err_msg=name)


@pytest.mark.parametrize("controller,sets", [("pid", {}), ("lqr", {"actuator_time_constant": 0.01,
                                                                  "sensor_delay_steps": 1, "sensor_seed": 3,
                                                                  "sensor_position_noise_std": 1e-4})])
def test_every_engine_gives_the_same_numbers(controller, sets):
    # The 0.5 s bump from the start (start_time 0), and 0.1 s of the response after it
    runs = {engine: quartercar.simulate(profile="bump", controller=controller, duration=0.6,
                                        set={**sets, "start_time": 0.0}, engine=engine)
            for engine in quartercar.ENGINES}
    offline = runs["offline"]
    assert offline.metrics["status"] == "finished" and offline.metrics["steps"] == 600
    assert offline.recording is None and offline.metrics["recording"] is None
    assert offline.body.shape == (600,) and abs(offline.body).max() > 0.01  # the bump moved the body
    same_numbers(offline, runs["inprocess"])
    same_numbers(offline, runs["composed"])
    same_numbers(offline, runs["processes"])


def test_a_recording_loads_back_to_the_same_run_and_the_cli_reads_it(tmp_path):
    path = str(tmp_path / "run.mcap")
    run = quartercar.simulate(profile="sine", controller="skyhook", duration=1.0, output=path)
    assert run.recording == path and os.path.getsize(path) > 10_000
    same_numbers(run, quartercar.load(path))
    printed = main_captured("metrics", path, "--json")  # the command's main(), in this process
    assert printed.returncode == 0, printed.stderr
    assert json.loads(printed.stdout)["rms_body_accel_mps2"] == pytest.approx(run.metrics["rms_body_accel_mps2"],
                                                                              abs=1e-12)


def test_bad_engines_and_what_offline_cannot_run_are_refused():
    with pytest.raises(ValueError, match="engine must be one of offline, batched, inprocess, composed, processes, "
                                         "got 'gazebo'"):
        quartercar.simulate(engine="gazebo")
    with pytest.raises(ValueError, match="^model: the offline engine runs the quarter car"):
        quartercar.simulate(set={"model": "half"}, duration=0.1)


def run_example(monkeypatch, capsys, name: str, *args: str) -> str:
    """`python examples/NAME ARGS` as a script (__main__, its own argv) in this process: its stdout."""
    script = os.path.join(ROOT, "examples", name)
    monkeypatch.setattr(sys, "argv", [script, *args])
    capsys.readouterr()
    runpy.run_path(script, run_name="__main__")  # an exception or sys.exit(non-zero) fails the test
    return capsys.readouterr().out


def test_the_examples_run(tmp_path, monkeypatch, capsys):
    table = run_example(monkeypatch, capsys, "compare_controllers.py", "--duration", "3")
    rows = {line.split()[0]: line.split()[1:] for line in table.splitlines()[1:]}
    assert set(rows) == {"passive", "p", "pi", "pid"} and rows["pid"][1] == "16.41"  # overshoot %, as the study's
    figure = tmp_path / "study.png"
    run_example(monkeypatch, capsys, "study_figure.py", "--duration", "1", "--output", str(figure))
    assert figure.stat().st_size > 20_000
