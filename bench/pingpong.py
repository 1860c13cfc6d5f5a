"""Transport floor: a minimal lockstep round trip with no executor.

Every process busy-polls `take_message` on plain rclpy subscriptions (the
cheapest way rclpy can receive), so the figure is what Python + rclpy + Fast
DDS can do on this machine, with none of the project's code in the loop.

Roles (one process each; run as `python -m bench.pingpong ROLE ...`):

* ``plant``: publishes a JointState "state" stamped t_k (and, with
  ``--road``, a Clock "tick"), then waits for the answers that carry t_k.
* ``controller``: answers each state with a JointState force stamped t_k.
* ``road``: answers each tick with a JointState sample stamped t_k + dt.
* ``recorder``: raw-subscribes to every topic and counts (never decodes).

``--contract`` gives every role the project's lockstep traffic instead: the plant
publishes tick (/clock), state, imu and the road it used; the road answers with a
stamped sample and a plain Float64; the controller with a stamped force and a
plain Float64 and reads the tick a second time, as rclpy's TimeSource does under
use_sim_time (road and recorder take their sim time from the tick reader they have
anyway); the recorder takes all eight topics.

``--packed`` moves the same messages the way the project's nodes do:
published as precompiled CDR bytes (quartercar_common.cdr, rclpy's raw publish) and
taken raw, decoding only what the role needs (the TimeSource reader stays typed,
as rclpy's is).

The plant prints one JSON line with steps/s. Topics are namespaced by
``--prefix`` so that concurrent runs on the same domain cannot mix.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from quartercar_common import cdr, contract

QOS = contract.loop_qos()  # the project's loop QoS, so the floor's histories are as deep as ours

TIME_SOURCE_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, depth=1)  # as rclpy's TimeSource

YIELD = True  # --no-yield: spin without giving the core away (pathological with more pollers than cores)


# --project-topics: the roles on the project's own topic names, so that a floor role can stand in for one
# of the project's nodes (`ros2 run quartercar_plant plant_node` with the floor's controller and road, say)
# and show what that node costs. Use a ROS domain of its own.
PROJECT_TOPICS = {"state": contract.PLANT_JOINT_STATES, "force": contract.actuator_force_stamped_topic(""),
                  "tick": contract.CLOCK, "sample": contract.road_sample_topic(""), "imu": contract.PLANT_IMU,
                  "plant_road": contract.PLANT_ROAD, "force_plain": contract.actuator_force_topic(""),
                  "displacement": contract.road_displacement_topic("")}


def topic(args, name: str) -> str:
    return PROJECT_TOPICS[name] if args.project_topics else args.prefix + name


def take(sub):
    with sub.handle:
        got = sub.handle.take_message(sub.msg_type, sub.raw)
    if got is None:
        if YIELD:
            os.sched_yield()
        return None
    return got[0]


def take_all(sub) -> None:
    """Drain a reader whose messages are not used (a TimeSource's /clock)."""
    while True:
        with sub.handle:
            if sub.handle.take_message(sub.msg_type, sub.raw) is None:
                return


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_ns(m) -> int:
    """A JointState's stamp: from the message, or from its CDR (raw takes)."""
    return cdr.read_clock(m) if isinstance(m, bytes) else ns(m.header.stamp)  # a header starts like a Clock


def set_ns(stamp, t: int) -> None:
    stamp.sec, stamp.nanosec = divmod(t, 1_000_000_000)


def wait_matched(checks, timeout=30.0) -> None:
    deadline = time.monotonic() + timeout
    while not all(c() for c in checks):
        if time.monotonic() > deadline:
            raise SystemExit("pingpong: peers did not match within 30 s")
        time.sleep(0.01)


def run_plant(node, args) -> None:
    state_pub = node.create_publisher(JointState, topic(args, "state"), QOS)
    force_sub = node.create_subscription(JointState, topic(args, "force"), lambda m: None, QOS, raw=args.packed)
    tick_pub = node.create_publisher(Clock, topic(args, "tick"), QOS) if args.road or args.contract else None
    extra_pubs = [(node.create_publisher(Imu, topic(args, "imu"), QOS), Imu()),
                  (node.create_publisher(JointState, topic(args, "plant_road"), QOS), JointState(name=["road"]))] \
        if args.contract else []
    road_sub = node.create_subscription(JointState, topic(args, "sample"), lambda m: None, QOS, raw=args.packed) \
        if args.road or args.contract else None
    checks = [lambda: state_pub.get_subscription_count() >= 1 + args.recorder,
              lambda: force_sub.get_publisher_count() >= 1]
    if args.road or args.contract:
        checks += [lambda: tick_pub.get_subscription_count() >= 1 + args.recorder,
                   lambda: road_sub.get_publisher_count() >= 1]
    if args.contract:  # /clock: road (answer), controller (TimeSource), recorder (record, with --recorder 1)
        checks += [lambda: tick_pub.get_subscription_count() >= 2 + args.recorder,
                   *[lambda pub=pub: pub.get_subscription_count() >= args.recorder for pub, _ in extra_pubs]]
    wait_matched(checks)
    time.sleep(0.5)  # let every match settle in both directions
    state = JointState(name=["body", "wheel"])
    tick = Clock()
    if args.packed:  # the same messages as bytes: (packer, arguments after the stamp) per publisher
        state_packer = cdr.JointStatePacker(state.name, 2, 2, 2)
        extra_packers = [(cdr.ImuPacker().pack, ((0.0,) * 3, (0.0,) * 3)),
                         (cdr.JointStatePacker(["road"], 0).pack, ((),))]
    dt = 1_000_000
    steps = args.steps
    warmup = min(500, steps // 10)
    t_start = None
    for k in range(steps + warmup):
        if k == warmup:
            t_start = time.perf_counter()
        t = k * dt
        if args.packed:
            tick_pub.publish(cdr.pack_clock(t))
            state_pub.publish(state_packer.pack(t, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)))
            for (pub, _), (pack, rest) in zip(extra_pubs, extra_packers):
                pub.publish(pack(t, *rest))
        else:
            if tick_pub is not None:
                set_ns(tick.clock, t)
                tick_pub.publish(tick)
            set_ns(state.header.stamp, t)
            state.position, state.velocity, state.effort = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
            state_pub.publish(state)
            for pub, msg in extra_pubs:
                set_ns(msg.header.stamp, t)
                pub.publish(msg)
        have_force = False
        have_road = road_sub is None
        while not (have_force and have_road):
            if not have_force:
                m = take(force_sub)
                have_force = m is not None and stamp_ns(m) == t
            if not have_road:
                m = take(road_sub)
                have_road = m is not None and stamp_ns(m) == t + dt
    elapsed = time.perf_counter() - t_start
    print(json.dumps({"steps": steps, "wall_time_s": elapsed, "steps_per_s": steps / elapsed}), flush=True)
    # tell the peers to stop
    set_ns(state.header.stamp, 0)
    state.name = ["stop"]
    for _ in range(3):
        state_pub.publish(state)
        if tick_pub is not None:
            tick.clock.sec = -1
            tick_pub.publish(tick)
        time.sleep(0.05)


def run_controller(node, args) -> None:
    pub = node.create_publisher(JointState, topic(args, "force"), QOS)
    sub = node.create_subscription(JointState, topic(args, "state"), lambda m: None, QOS, raw=args.packed)
    plain = node.create_publisher(Float64, topic(args, "force_plain"), QOS) if args.contract else None
    sim_time = (node.create_subscription(Clock, topic(args, "tick"), lambda m: None, TIME_SOURCE_QOS)
                if args.contract else None)
    out, out_plain = JointState(name=["actuator"]), Float64()
    force_packer = cdr.JointStatePacker(out.name, 0, 0, 1)
    while True:
        if sim_time is not None:
            take_all(sim_time)
        m = take(sub)
        if m is None:
            continue
        if args.packed:
            m = cdr.read_joint_state(m)
            if m.name and m.name[0] == "stop":
                return
            force = -1000.0 * m.position[0]
            pub.publish(force_packer.pack(m.stamp_ns, (), (), (force,)))
            plain.publish(cdr.pack_float64(force))
            continue
        if m.name and m.name[0] == "stop":
            return
        out.header.stamp = m.header.stamp
        out.effort = [-1000.0 * m.position[0]]
        pub.publish(out)
        if plain is not None:
            out_plain.data = out.effort[0]
            plain.publish(out_plain)


def run_road(node, args) -> None:
    pub = node.create_publisher(JointState, topic(args, "sample"), QOS)
    sub = node.create_subscription(Clock, topic(args, "tick"), lambda m: None, QOS, raw=args.packed)
    plain = node.create_publisher(Float64, topic(args, "displacement"), QOS) if args.contract else None
    out, out_plain = JointState(name=["road"]), Float64()
    sample_packer = cdr.JointStatePacker(out.name, 1)
    while True:
        m = take(sub)
        if m is None:
            continue
        if args.packed:
            t = cdr.read_clock(m)
            if t < 0:
                return
            for stamp in ((0, t + 1_000_000) if args.project_topics and t == 0 else (t + 1_000_000,)):
                pub.publish(sample_packer.pack(stamp, (0.0,)))
                plain.publish(cdr.pack_float64(0.0))
            continue
        if m.clock.sec < 0:
            return
        if args.project_topics and ns(m.clock) == 0:  # the project's plant needs t_0 as well (first-order hold)
            set_ns(out.header.stamp, 0)
            out.position = [0.0]
            pub.publish(out)
            if plain is not None:
                plain.publish(out_plain)
        set_ns(out.header.stamp, ns(m.clock) + 1_000_000)
        out.position = [0.0]
        pub.publish(out)
        if plain is not None:
            plain.publish(out_plain)


def run_recorder(node, args) -> None:
    topics = [(JointState, "state"), (JointState, "force"), (Clock, "tick"), (JointState, "sample")]
    if args.contract:
        topics += [(Imu, "imu"), (JointState, "plant_road"), (Float64, "force_plain"), (Float64, "displacement")]
    subs = [node.create_subscription(t, topic(args, n), lambda m: None, QOS, raw=True) for t, n in topics]
    counts = [0] * len(subs)
    idle_since = None
    started = False
    while True:
        took = False
        for i, s in enumerate(subs):
            if take(s) is not None:
                counts[i] += 1
                took = started = True
        if took:
            idle_since = None
        elif started:
            idle_since = idle_since or time.monotonic()
            if time.monotonic() - idle_since > 1.0:
                print(json.dumps({"recorder_counts": counts}), flush=True)
                return


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.pingpong")
    parser.add_argument("role", choices=("plant", "controller", "road", "recorder"))
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--prefix", default="/bench_pp/")
    parser.add_argument("--road", action="store_true", help="plant: also wait for a road answer")
    parser.add_argument("--recorder", type=int, default=0, help="plant: a raw recorder will subscribe")
    parser.add_argument("--contract", action="store_true", help="the project's lockstep topics (see above)")
    parser.add_argument("--project-topics", action="store_true",
                        help="the project's topic names instead of --prefix ones (see PROJECT_TOPICS)")
    parser.add_argument("--packed", action="store_true",
                        help="with --contract: publish packed CDR and take raw, as the project's nodes (see above)")
    parser.add_argument("--no-yield", action="store_true", help="pure spin: no sched_yield() on an empty take")
    args = parser.parse_args(argv)
    if args.packed and not args.contract:
        parser.error("--packed needs --contract")
    global YIELD
    YIELD = not args.no_yield
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"pingpong_{args.role}")
    try:
        {"plant": run_plant, "controller": run_controller, "road": run_road, "recorder": run_recorder}[args.role](
            node, args)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
