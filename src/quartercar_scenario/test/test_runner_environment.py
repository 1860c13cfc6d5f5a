"""The environment a Runner gives its node processes."""
from quartercar_scenario.runner import Runner


def test_nodes_get_one_blas_thread_unless_the_user_chose():
    # OpenBLAS's spinning workers at SCHED_FIFO starved a realtime LQR run's other nodes until discovery timed out
    assert Runner(domain_id=231, environ={}).environ["OPENBLAS_NUM_THREADS"] == "1"
    assert Runner(domain_id=231, environ={"OPENBLAS_NUM_THREADS": "2"}).environ["OPENBLAS_NUM_THREADS"] == "2"
