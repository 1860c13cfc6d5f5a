"""The pytest plugin of quartercar (entry point pytest11): test a controller node against the plant.

    def test_my_controller(quartercar_run):
        run = quartercar_run(controller_command=["python3", "my_controller.py"], profile="step", duration=3.0)
        assert run.metrics["settling_time_s"] < 1.0

Each test that uses the fixture gets a ROS domain of its own, leased (no other test, worker or session on
this host takes it), with localhost-only discovery unless the environment already chose a range: the nodes
of one test never hear another's, and the user's node sees the run's domain through its environment.
"""
from __future__ import annotations

import os

import pytest


@pytest.fixture
def quartercar_run(monkeypatch):
    """A callable that runs one lockstep scenario and returns its quartercar.Run.

    ``run(controller=NAME | controller_command=[...], profile="step", duration=10.0, set={...},
    engine=None, output=None, time_step=1e-3)``: the arguments of quartercar.simulate. Runs started
    in one test share its domain, one after another.
    """
    import quartercar
    from quartercar_scenario.domain_lease import choose_domain

    domain, _, lease = choose_domain({k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"})
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    if not os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    try:
        yield quartercar.simulate
    finally:
        lease.release()
