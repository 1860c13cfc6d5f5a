"""The sweep's local Dask cluster serves no HTTP unless asked: no socket listens but the scheduler's and the
workers' TLS comm ports (distributed's dashboard_address=None alone leaves an HTTP server on 8787)."""
import os

import psutil

from quartercar_scenario.sweep import dask_client


def listening_ports(pid: int) -> set[int]:
    return {c.laddr.port for c in psutil.Process(pid).net_connections("inet") if c.status == psutil.CONN_LISTEN}


def cluster_ports(client, before: set[int]) -> tuple[set[int], set[int]]:
    """(every port the cluster's processes listen on, the ports of its comms: scheduler, workers, nannies);
    before: what this process listened on before the cluster (the test session's own)."""
    info = client.scheduler_info()
    comms = {int(address.rsplit(":", 1)[1]) for address in [info["address"], *info["workers"]]}
    comms |= {int(w["nanny"].rsplit(":", 1)[1]) for w in info["workers"].values() if w.get("nanny")}
    pids = {os.getpid(), *client.run(os.getpid).values(), *(p.pid for p in psutil.Process().children(recursive=True))}
    return set().union(*(listening_ports(pid) for pid in pids)) - before, comms


def test_the_local_cluster_listens_only_on_its_tls_comm_ports():
    before = listening_ports(os.getpid())
    with dask_client(1) as client:
        assert client.submit(sum, [1, 2]).result() == 3
        assert client.scheduler_info()["address"].startswith("tls://127.0.0.1:")
        listening, comms = cluster_ports(client, before)
        assert "dashboard" not in client.scheduler_info()["services"]
    assert listening == comms and len(comms) == 3  # the scheduler, the worker, its nanny


def test_the_dashboard_only_when_asked_for():
    before = listening_ports(os.getpid())
    with dask_client(1, dashboard="127.0.0.1:0") as client:
        port = client.scheduler_info()["services"]["dashboard"]
        listening, comms = cluster_ports(client, before)
    assert listening - comms == {port}
