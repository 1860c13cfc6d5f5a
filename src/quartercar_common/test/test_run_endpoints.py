"""RunEndpoints from plain data: open until the start, then the run's publishers alone, strangers counted."""
from quartercar_common.run_endpoints import RunEndpoints

OURS, STRANGER, LATE = b"\x01" * 16, b"\x02" * 16, b"\x03" * 16


def test_everything_is_taken_until_the_start_then_only_the_runs_publishers():
    warnings = []
    endpoints = RunEndpoints(warnings.append)
    assert endpoints.accepts("/t", STRANGER) and not endpoints.closed   # before the start: anyone
    endpoints.close({"/t": {OURS}, "/u": set()})
    assert endpoints.accepts("/t", OURS)
    assert [endpoints.accepts("/t", STRANGER) for _ in range(3)] == [False] * 3
    assert not endpoints.accepts("/u", OURS)                             # per topic: ours on /t only
    assert not endpoints.accepts("/v", OURS)                             # a topic with nobody at the start
    assert endpoints.accepts("/t", None)                                 # no GID known: taken, as before
    assert endpoints.foreign == {"/t": 3, "/u": 1, "/v": 1} and endpoints.total == 5
    assert len(warnings) == 3 and warnings[0].startswith("/t: dropped a message")  # once per topic


def test_a_controller_the_run_switches_to_is_admitted_after_the_start():
    endpoints = RunEndpoints(lambda line: None)
    endpoints.admit({"/t": {LATE}})          # before the start: nothing to admit to
    endpoints.close({"/t": {OURS}})
    assert not endpoints.accepts("/t", LATE)
    endpoints.admit({"/t": {LATE}})
    assert endpoints.accepts("/t", LATE) and endpoints.total == 1
