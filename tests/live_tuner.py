"""A parameter set live during a run, from a process of its own: `tuned_run`, for the tests of what the recording
makes of it."""
import subprocess
import sys
import textwrap

# argv: at sim time (s) or "stepping" (realtime: once the plant steps), node, parameter, value. Prints the newest
# sim time (ns) seen when it asked, and whether the node accepted the value (spinning for the answer takes newer
# clocks, so the time is saved first).
TUNER = textwrap.dedent("""
    import sys
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    from rosgraph_msgs.msg import Clock
    from quartercar_common import contract

    rclpy.init()
    node = rclpy.create_node("tuner")
    seen = {"ns": -1}
    node.create_subscription(Clock, contract.CLOCK, lambda m: seen.update(ns=contract.stamp_to_ns(m.clock)),
                             contract.loop_qos())
    client = AsyncParameterClient(node, sys.argv[2])
    # Found before the time comes, so that the change is asked for at once then (a short run's steps go on).
    for _ in range(120):
        if client.wait_for_services(timeout_sec=1.0):
            break
    if sys.argv[1] == "stepping":  # realtime, no /clock: once the plant's first state is out
        from sensor_msgs.msg import JointState
        stepping = []
        node.create_subscription(JointState, contract.PLANT_JOINT_STATES, stepping.append, contract.loop_qos())
        while not stepping:
            rclpy.spin_once(node, timeout_sec=0.01)
    else:
        while seen["ns"] < float(sys.argv[1]) * 1e9:
            rclpy.spin_once(node, timeout_sec=0.01)
    asked_ns = seen["ns"]
    future = client.set_parameters([Parameter(sys.argv[3], value=float(sys.argv[4]))])
    rclpy.spin_until_future_complete(node, future, timeout_sec=30)
    answer = future.result()  # None: no answer within 30 s (the run may have ended first)
    print(asked_ns, answer.results[0].successful if answer is not None else "unanswered", flush=True)
""")


def tuned_run(runner, tmp_path, scenario, node: str, name: str, value: float, at_s: float | None = 0.3,
              composed: bool = False):
    """Run `scenario` (composed: in one container process) while a tuner sets `node`'s `name` to `value` once sim
    time reaches at_s (None: once the plant steps, for a realtime run); the recording's path and the newest sim time
    (ns) the tuner had seen when it asked."""
    script = tmp_path / "tuner.py"
    script.write_text(TUNER)
    when = "stepping" if at_s is None else str(at_s)
    tuner = subprocess.Popen([sys.executable, str(script), when, node, name, str(value)], stdout=subprocess.PIPE,
                             text=True)
    output = str(tmp_path / "tuned.mcap")
    try:
        runner.run(scenario, output, composed=composed)
        said, _ = tuner.communicate(timeout=60)
    finally:
        if tuner.poll() is None:
            tuner.kill()
            tuner.wait()
    seen_ns, successful = said.split()
    assert successful == "True", f"the tuner's set_parameters of {node} {name}: {successful}"
    return output, int(seen_ns)
