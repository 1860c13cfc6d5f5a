"""The study's fast path changes nothing but the time: rows run composed on the worker pool equal the same rows
run one process per node, realism rows (actuator, sensors with noise, 200 Hz control) among them."""
from quartercar_analysis.recording_metrics import metrics_of
from quartercar_scenario import study
from quartercar_scenario.pool import RunPool
from quartercar_scenario.study import execute, execute_pool, run_row, study_runs

# Timings differ from one run of the same loop to the next; the recording's path too.
TIMINGS = {"wall_time_s", "steps_per_s", "recording", "answer_wait_p50_us", "answer_wait_p99_us", "recorded_fraction",
           "controller_compute_p50_us", "controller_compute_p99_us"}


def rows(done) -> list[dict]:
    return [{k: v for k, v in run_row(item, result, data).items() if k not in TIMINGS} for item, result, data in done]


def test_pool_rows_equal_the_separate_process_rows(runner, tmp_path):
    # The study has no swap row; of its realism rows, "all three" has each of the others' options: the actuator,
    # the sensors with noise and 200 Hz control. One row per pool worker.
    chosen = [run for run in study_runs(1.0)
              if (run.group, run.road, run.controller) == ("study", "step", "pid")
              or (run.group == "realism" and run.controller == "all three")]
    assert len(chosen) == 2 and [run.group for run in chosen] == ["study", "realism"]
    assert set(study.REALISM["all three"]) == {name for setting, sets in study.REALISM.items()
                                               if setting != "all three" for name in sets}
    assert not any(run.scenario.swaps for run in study_runs(1.0))
    with RunPool(2, str(tmp_path / "logs")) as pool:
        composed = execute_pool(pool, chosen, str(tmp_path / "pool"))
    processes = execute(runner, chosen, str(tmp_path / "processes"))
    assert [result.status for _, result, _ in composed] == ["finished"] * 2
    for a, b in zip(rows(composed), rows(processes)):
        assert a == b, {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k)}
    assert metrics_of(composed[0][2])["steps"] == 1000  # the rows are whole runs, not empty ones
