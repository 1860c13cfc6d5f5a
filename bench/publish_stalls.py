"""Publish stalls of a deep reliable writer: one loop-like writer at 1 kHz, two reader processes.

The writer publishes a packed JointState every 1 ms on the project's loop QoS (RELIABLE, KEEP_LAST
contract.LOOP_DEPTH) and times every publish() call; two raw readers take what arrives every 5 ms,
as the recorder does. With Fast DDS's default writer heartbeat (3 s), a few publish() calls a second
block for 1-2 ms here: a heartbeat makes the readers acknowledge, and the writer then works through
every sample published since the last acknowledgement while its readers and writers wait. The
profile quartercar applies (quartercar_common/fastdds_profile.xml) shortens the heartbeat, so each
acknowledgement covers fewer samples (docs/performance.md).

Run: python -m bench.publish_stalls [--seconds 20] [--depth N] [--fastdds-defaults]
Prints one JSON line. --fastdds-defaults leaves Fast DDS's own profile (no quartercar XML).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

PERIOD_S = 1e-3
STALL_S = 1e-3       # a publish() this long makes a 1 kHz step late on its own
SLOW_S = 300e-6
TOPIC = "/bench_stalls/state"


def _qos(depth: int):
    from quartercar_common import contract
    return contract.loop_qos(depth)


def run_reader(depth: int, seconds: float) -> None:
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # the writer's SIGTERM ends us
    node = rclpy.create_node(f"stalls_reader_{os.getpid()}")
    sub = node.create_subscription(JointState, TOPIC, lambda _: None, _qos(depth), raw=True)
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            with sub.handle:
                while sub.handle.take_message(sub.msg_type, True) is not None:
                    pass
            time.sleep(0.005)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def run_writer(depth: int, seconds: float, readers: int) -> dict:
    import rclpy
    from sensor_msgs.msg import JointState

    from quartercar_common import cdr

    children = [subprocess.Popen([sys.executable, "-m", "bench.publish_stalls", "--reader", "--depth", str(depth),
                                  "--seconds", str(seconds + 30)]) for _ in range(readers)]
    rclpy.init()
    node = rclpy.create_node("stalls_writer")
    try:
        pub = node.create_publisher(JointState, TOPIC, _qos(depth))
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < readers:
            if time.monotonic() > deadline:
                raise SystemExit("publish_stalls: the readers did not match within 30 s")
            time.sleep(0.05)
        time.sleep(1.0)  # both sides of every match settled
        packer = cdr.JointStatePacker(["body", "wheel"], 2, 2, 2)
        steps = int(seconds / PERIOD_S)
        durations = []
        t0 = time.monotonic()
        for k in range(steps):
            wake = t0 + k * PERIOD_S
            remaining = wake - time.monotonic()  # read once: a second read may already be past the wake time
            if remaining > 3e-4:
                time.sleep(remaining - 2e-4)
            while time.monotonic() < wake:
                pass
            data = packer.pack(k * 1_000_000, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
            start = time.perf_counter()
            pub.publish(data)
            durations.append(time.perf_counter() - start)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for child in children:
            child.terminate()
        for child in children:
            child.wait(timeout=10)
    durations.sort()
    stalls = sum(1 for d in durations if d > STALL_S)
    return {"depth": depth, "readers": readers, "seconds": seconds, "publishes": len(durations),
            "profile": os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "") or "Fast DDS defaults",
            "p50_us": durations[len(durations) // 2] * 1e6, "p99_us": durations[int(len(durations) * 0.99)] * 1e6,
            "max_us": durations[-1] * 1e6, "over_300us": sum(1 for d in durations if d > SLOW_S),
            "over_1ms": stalls, "over_1ms_per_s": stalls / seconds}


def main(argv=None) -> int:
    from quartercar_common import contract

    parser = argparse.ArgumentParser(prog="python -m bench.publish_stalls")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--depth", type=int, default=contract.LOOP_DEPTH)
    parser.add_argument("--readers", type=int, default=2)
    parser.add_argument("--fastdds-defaults", action="store_true", help="no quartercar profile: Fast DDS's own")
    parser.add_argument("--reader", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.reader:
        run_reader(args.depth, args.seconds)
        return 0
    from quartercar_common.discovery import discovery_defaults
    if args.fastdds_defaults:
        os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    else:
        discovery_defaults()
    print(json.dumps(run_writer(args.depth, args.seconds, args.readers)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
