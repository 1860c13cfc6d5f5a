"""sweep.execute on an in-process Dask cluster with a stand-in for the run task: ordering, what counts as a
result, retries. (The real task, with node processes, is tests/test_sweep.py.)"""
import pytest

from quartercar_scenario import sweep
from quartercar_scenario.study_file import load_study

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as c, \
            distributed.Client(c) as cl:
        yield cl


@pytest.fixture
def study(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("controllers: [passive, p, pid]\nduration: 1\ngrid: {kp: [1000.0]}\n")
    return load_study(str(path))


CALLS: dict = {}        # attempts per run label (module-level: Dask pickles module functions by reference,
FIRST = {"status": ""}  # so the in-process worker sees these very objects)


def fake_run_task(task):
    """Run 001: FIRST["status"] on its first attempt; every other attempt and run: finished."""
    CALLS[task["label"]] = CALLS.get(task["label"], 0) + 1
    status = FIRST["status"] if task["label"] == "001-step-p" and CALLS[task["label"]] == 1 else "finished"
    return {"label": task["label"], "status": status, "message": "" if status == "finished" else "starved",
            "metrics": {"peak_body_displacement_m": 0.05}, "domain_id": 7, "host": "h", "start_time": 1.0,
            "end_time": 3.5}


@pytest.fixture
def fake(monkeypatch):
    CALLS.clear()
    monkeypatch.setattr(sweep, "run_task", fake_run_task)
    return FIRST


@pytest.mark.parametrize("retries,status,attempts", [(0, "road_lost", 1), (1, "finished", 2)])
def test_a_run_without_result_is_retried_only_when_asked(client, study, fake, retries, status, attempts):
    fake["status"] = "road_lost"
    outcome = sweep.execute(study, client, "/tmp/unused", retries=retries, batched=False)  # the node runs' task
    assert [r["run"] for r in outcome.rows] == ["000-step-passive", "001-step-p", "002-step-pid"]
    row = outcome.rows[1]
    assert (row["status"], row["attempts"], CALLS["001-step-p"]) == (status, attempts, attempts)
    assert row["run_wall_s"] == 2.5 and row["kp"] == 1000.0
    assert len(outcome.failed) == (1 if status == "road_lost" else 0)
    assert outcome.workers == 1


def test_a_diverged_run_is_a_result_and_not_retried(client, study, fake):
    fake["status"] = "diverged"
    outcome = sweep.execute(study, client, "/tmp/unused", retries=3, batched=False)
    assert outcome.rows[1]["status"] == "diverged" and CALLS["001-step-p"] == 1 and not outcome.failed
