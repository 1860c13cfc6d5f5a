"""`quartercar sweep` on a Dask cluster of 2 worker processes: 4 real lockstep runs of 0.6 s (the step at 0.1 s), in
parallel."""
import csv
import json
import os
import re
import subprocess

import numpy as np
import pytest

from quartercar_analysis.offline import run_offline
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road

STUDY = """
name: tiny
profile: step
controllers: [passive, pid]
duration: 0.6
set: {start_time: 0.1}
grid:
  suspension_stiffness: [18000.0, 9000.0]
plot: {x: suspension_stiffness, metrics: [peak_body_displacement_m]}
"""


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """An 'existing' cluster for `--scheduler`: worker processes, as on a real one (daemonic, with nannies), on
    TLS with credentials made for it; yields the cluster and the client's --tls-* options."""
    distributed = pytest.importorskip("distributed")
    from distributed.security import Security

    security = Security.temporary()
    directory = tmp_path_factory.mktemp("tls")
    options = []
    for option, pem in (("--tls-ca-file", security.tls_ca_file), ("--tls-cert", security.tls_client_cert),
                        ("--tls-key", security.tls_client_key)):
        (directory / option).write_text(pem)
        options += [option, str(directory / option)]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  security=security) as c:
        yield c, options


def test_sweep_on_two_dask_workers_matches_the_offline_loop_run_by_run(cluster, tmp_path):
    cluster, tls = cluster
    assert cluster.scheduler_address.startswith("tls://")
    study = tmp_path / "tiny.yaml"
    study.write_text(STUDY)
    report = tmp_path / "report"
    result = subprocess.run(["quartercar", "sweep", str(study), "--scheduler", cluster.scheduler_address, *tls,
                             "--runs-dir", str(tmp_path / "runs"), "--report-dir", str(report), "--record"],
                            capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "warning" not in result.stderr
    # The summary's counts; its wall time is the machine's and not checked, only the runs/min that follow from it.
    summary = re.search(r"^4 runs in ([0-9.]+) s on 2 worker\(s\): ([0-9.]+) runs/min$", result.stdout, re.M)
    assert summary, result.stdout[-2000:]
    wall, per_minute = float(summary[1]), float(summary[2])
    assert per_minute == pytest.approx(60.0 * 4 / wall, rel=0.05 / wall + 0.005)   # the wall printed to 0.1 s
    rows = json.loads((report / "sweep.json").read_text())
    assert [r["run"] for r in rows] == ["000-step-passive", "001-step-pid", "002-step-passive", "003-step-pid"]
    for row in rows:
        assert row["status"] == "finished" and row["steps"] == 600, row
        ks = row["suspension_stiffness"]
        control = PassiveController() if row["controller"] == "passive" else PidController(PidSettings())
        reference = run_offline(QuarterCarParameters(suspension_stiffness=ks), make_road("step", start_time=0.1),
                                control, 0.6)
        # The swept value reached the plant: each run is the offline loop at its own ks.
        assert row["peak_body_displacement_m"] == pytest.approx(np.max(np.abs(reference.body_displacement_m)),
                                                                abs=1e-9), row["run"]
        assert os.path.isfile(row["recording"])
    assert rows[0]["peak_body_displacement_m"] != pytest.approx(rows[2]["peak_body_displacement_m"], rel=1e-3)
    assert len({r["worker_pid"] for r in rows}) == 2            # both worker processes ran runs
    # Runs that overlapped in time were on different ROS domains.
    for a in rows:
        for b in rows:
            if a is not b and a["start_time"] < b["end_time"] and b["start_time"] < a["end_time"]:
                assert a["domain_id"] != b["domain_id"], (a["run"], b["run"])
    with open(report / "sweep.csv", newline="") as stream:
        table = list(csv.DictReader(stream))
    assert [float(r["suspension_stiffness"]) for r in table] == [18000.0, 18000.0, 9000.0, 9000.0]
    assert "| 003-step-pid | step | pid | 9000 | finished |" in (report / "sweep.md").read_text()
    assert (report / "peak_body_displacement_m.png").stat().st_size > 10_000


def test_a_plain_tcp_scheduler_is_warned_about(tmp_path, capsys):
    from quartercar_cli.main import main  # in this process: a dry run connects to nothing

    study = tmp_path / "tiny.yaml"
    study.write_text(STUDY)
    code = main(["sweep", str(study), "--scheduler", "tcp://127.0.0.1:9", "--dry-run"])
    assert "is not tls://: anyone who can reach it can run code" in capsys.readouterr().err and code == 0
