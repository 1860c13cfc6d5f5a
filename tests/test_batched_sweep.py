"""Batches on Dask workers: `quartercar sweep` on the batched engine (the runs it can take give the rows the recorded
node runs give; the runs it cannot take, realtime, are left to the nodes) and `quartercar optimize`'s evaluator."""
import numpy as np
import pytest

from quartercar_scenario import optimize, sweep
from quartercar_scenario.batched import sweep_groups
from quartercar_scenario.scenario import Scenario
from quartercar_scenario.study_file import load_study

STUDY = """
name: tiny
profile: bump
controllers: [passive, pid]
duration: 1.0
grid:
  suspension_stiffness: [18000.0, 9000.0]
  kp: [2044.0, 4000.0]
plot: {x: suspension_stiffness, metrics: [peak_body_displacement_m]}
"""
# What differs between two runs of the same physics: the clock's, the recorder's and the placement's (and the
# controller's compute time, which the compiled loop does not measure).
OWN = {"wall_time_s", "steps_per_s", "recorded_fraction", "recording", "run_wall_s", "domain_id", "host",
       "worker_pid", "start_time", "end_time", "message", "controller_compute_p50_us", "controller_compute_p99_us"}


@pytest.fixture(scope="module")
def client():
    with sweep.dask_client(2) as client:  # the sweeps' own local cluster
        yield client


def test_batched_rows_equal_the_recorded_runs_rows(tmp_path, client):
    path = tmp_path / "tiny.yaml"
    path.write_text(STUDY)
    study = load_study(str(path))
    assert len(sweep_groups(study.runs())) == 2  # passive and pid: one batch each
    batched = sweep.execute(study, client, str(tmp_path / "runs"), batched=True).rows
    recorded = sweep.execute(study, client, str(tmp_path / "runs"), batched=False).rows
    assert [r["run"] for r in batched] == [r["run"] for r in recorded] and len(batched) == 8
    for mine, theirs in zip(batched, recorded):
        assert mine["recording"] is None and theirs["recording"]
        assert set(mine) == set(theirs)
        for key, value in theirs.items():
            if key in OWN:
                continue
            if isinstance(value, float):
                assert mine[key] == pytest.approx(value, rel=1e-9, abs=1e-9), (mine["run"], key)
            else:
                assert mine[key] == value, (mine["run"], key)
    # the passive runs ignore kp, as their nodes do: the same numbers for both kp
    passive = [r for r in batched if r["controller"] == "passive" and r["suspension_stiffness"] == 9000.0]
    assert passive[0]["rms_body_accel_mps2"] == passive[1]["rms_body_accel_mps2"]


def test_runs_the_batched_engine_cannot_take_are_left_to_the_nodes(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(STUDY + "mode: realtime\n")
    assert sweep_groups(load_study(str(path)).runs()) == []


def test_optimize_workers_get_whole_batches_and_give_the_local_numbers(client):
    scenario = Scenario(profile="iso8608", controller="passive", duration=1.5, sets={"road_class": "D"})
    search = optimize.Search(scenario, [optimize.parse_vary("suspension_stiffness=10000:40000", scenario)],
                             ["weighted_rms_body_accel_mps2"])
    designs = search.designs(np.array([[12e3], [30e3], [20e3]]))
    local = optimize.local_evaluator(scenario)(designs)
    remote = optimize.dask_evaluator(client, scenario, 2)(designs)
    assert [m["weighted_rms_body_accel_mps2"] for m in remote] == [m["weighted_rms_body_accel_mps2"] for m in local]
    assert len({m["weighted_rms_body_accel_mps2"] for m in local}) == 3
