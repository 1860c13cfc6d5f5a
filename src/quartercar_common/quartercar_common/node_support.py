"""Start-up, parameters and shutdown shared by the quartercar nodes.

Every node exits with one clear line on stderr for a bad input instead of a
traceback, validates a --params-file before rclpy sees it (rclpy's parser
answers with an RCLError from C code), and stops cleanly on SIGINT/SIGTERM.
"""
from __future__ import annotations

import ctypes
import gc
import math
import signal
import sys
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from quartercar_common import params_file, polling
from quartercar_common.discovery import discovery_defaults
from quartercar_common.settings import SettingError, SettingSpec

EXIT_BAD_INPUT = 2


REALTIME_TIMER_SLACK_NS = 1000  # a realtime wait's thread: its timed waits end within 1 us of their timeout
_PR_SET_TIMERSLACK = 29


def set_timer_slack(nanoseconds: int) -> bool:
    """Let the calling thread's timed waits overshoot by at most this much (Linux; the default is 50 us at
    normal scheduling, 0 under SCHED_FIFO). A tighter slack lets a deadline loop sleep closer to its deadline
    and busy-wait less of each period. False where the kernel refuses it."""
    try:
        return ctypes.CDLL(None).prctl(_PR_SET_TIMERSLACK, nanoseconds, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


class StartupError(Exception):
    """A problem found before the node runs; its message is printed as is."""


def check_params_files(args: list[str]) -> None:
    """params_file.check_params_files, its error raised as a StartupError (run_node's one-line exit)."""
    try:
        params_file.check_params_files(args)
    except params_file.ParamsFileError as error:
        raise StartupError(str(error)) from None


def check_params_file(path: str) -> None:
    """params_file.check_params_file, its error raised as a StartupError."""
    try:
        params_file.check_params_file(path)
    except params_file.ParamsFileError as error:
        raise StartupError(str(error)) from None


def parameter_descriptor(spec: SettingSpec) -> ParameterDescriptor:
    """What `ros2 param describe` shows: the description with its unit, the range, read_only.

    Statically typed, as the default value's type: rclpy refuses a value of another type in its words, so a
    parameter never changes type (an integer for a double is made a double first: integers_as_doubles)."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    descriptor = ParameterDescriptor(name=spec.name, read_only=spec.read_only,
                                     description=f"{spec.description}{unit}".strip(),
                                     additional_constraints=spec.rule())
    if spec.type is float and (spec.minimum is not None or spec.maximum is not None):
        low = -math.inf if spec.minimum is None else spec.minimum
        high = math.inf if spec.maximum is None else spec.maximum
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    elif spec.type is int and spec.minimum is not None and spec.maximum is not None:
        descriptor.integer_range = [IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
    return descriptor


def declare_settings(node, settings_class, overrides: dict | None = None, skip: tuple[str, ...] = (),
                     only: tuple[str, ...] | None = None) -> dict:
    """Declare one ROS parameter per field of a Settings dataclass and return their values.

    Each descriptor comes from the field's metadata (unit, description, range, read_only)."""
    values = {}
    for spec in settings_class.specs():
        if spec.name in skip or (only is not None and spec.name not in only):
            continue
        default = (overrides or {}).get(spec.name, spec.default)
        if default is None:  # an unset optional value (the road's amplitude): the node passes its own
            continue
        # A -p or --params-file value is checked here first, so that a bad one is refused in our words
        # rather than by rclpy's range check (rclpy 7.1 keeps the overrides in _parameter_overrides).
        given = node._parameter_overrides.get(spec.name)
        if given is not None:
            default = spec.check(given.value, getattr(settings_class, "error", SettingError))
        elif spec.type is float and isinstance(default, int) and not isinstance(default, bool):
            default = float(default)
        values[spec.name] = node.declare_parameter(spec.name, default, parameter_descriptor(spec),
                                                   ignore_override=True).value
    integers_as_doubles(node)
    return values


def integers_as_doubles(node) -> None:
    """Let `ros2 param set NODE kp 3000` (an integer, as ros2param types it) set a double parameter to 3000.0,
    as `-p kp:=3000` does at start-up, instead of rclpy's type refusal; any other type change is still refused
    in rclpy's words. Registered once per node: rclpy joins the lists of all its pre-set callbacks."""
    if getattr(node, "_integers_as_doubles", False):
        return
    node._integers_as_doubles = True

    def declared_double(name: str) -> bool:
        if not node.has_parameter(name):
            return False
        descriptor = node.describe_parameter(name)
        return descriptor.type == ParameterType.PARAMETER_DOUBLE and not descriptor.dynamic_typing

    def to_double(parameters: list[Parameter]) -> list[Parameter]:
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.type_ == Parameter.Type.INTEGER and declared_double(p.name) else p for p in parameters]

    node.add_pre_set_parameters_callback(to_double)


def settings_guard(node, names: tuple[str, ...], apply: Callable[[dict], None]):
    """Register a set-parameters callback: changes to `names` go through apply(changes).

    apply raises ValueError to refuse; the reason reaches `ros2 param set`.
    """
    def callback(params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in names}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            apply(changes)
        except ValueError as error:
            node.get_logger().warning(f"refused parameter change: {error}")
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)


def drive_sim_clock(node, every_ns: int = 0) -> Callable[[int], None] | None:
    """For a node that reads /clock itself (the road answers it, the recorder records it): on sim
    time, drop rclpy's TimeSource reader of /clock and return a function that sets the node's
    clock from the node's own reader instead (None on wall time). With every_ns, the clock is set
    only once that much sim time has passed since the last setting (a Time object per call costs).

    Why: every /clock reader adds to the plant's publish of every step, on the lockstep round trip, and a
    second reader in the same node only repeats the first. Uses the TimeSource's private parts of
    rclpy 7.1 (pinned in requirements.txt).
    """
    source = node._time_source
    if not source.ros_time_is_active:
        return None
    if source._clock_sub is not None:
        node.destroy_subscription(source._clock_sub)
        source._clock_sub = None
    clock = node.get_clock()
    last_ns = [None]

    def set_time(time_ns: int) -> None:
        if last_ns[0] is not None and 0 <= time_ns - last_ns[0] < every_ns:
            return
        if source.ros_time_is_active:  # use_sim_time may have been switched off since
            last_ns[0] = time_ns
            clock.set_ros_time_override(Time(nanoseconds=time_ns, clock_type=ClockType.ROS_TIME))
    return set_time


class _Shutdown:
    """Set by SIGINT/SIGTERM. rclpy's own handler does not wake the EventsExecutor,
    and a loop that does not spin would swallow the signal, so loops poll this."""

    signal_number: int | None = None
    count = 0  # signals so far: a wait that must outlast the first one can still end on the next

    @property
    def requested(self) -> bool:
        return self.signal_number is not None

    def request(self, signal_number, _frame=None) -> None:
        self.signal_number = signal_number
        self.count += 1


shutdown = _Shutdown()


def spin_events(node) -> None:
    """Spin in slices, so that a signal is seen within 0.1 s: on sim time (lockstep), busy-polling
    between messages; otherwise blocking until a message comes (polling.py). In one process with
    others (intra-process), with the EventsExecutor (it hands over messages far faster than the default one)."""
    if polling.polls(node):
        polling.spin_polling(node, lambda: shutdown.requested)
        return
    if polling.takes_raw(node):
        polling.spin_waiting(node, lambda: shutdown.requested)
        return
    executor = EventsExecutor()
    executor.add_node(node)
    while not shutdown.requested:
        executor.spin_once(timeout_sec=0.1)


def freeze_startup_objects() -> None:
    """Exempt what start-up built (rclpy, numpy, scipy, the node) from the garbage collector.
    They live for the whole run, and a full collection that scans them pauses the process for many steps
    of a 1 kHz loop; after the freeze it scans only what came since (docs/performance.md)."""
    gc.collect()
    gc.freeze()


def run_node(make_node: Callable[[], object], args: list[str] | None = None,
             spin: Callable[[object], None] | None = None) -> int:
    """Create and spin a node; one-line errors and exit code 2 for bad input."""
    args = sys.argv if args is None else args
    program = args[0].rsplit("/", 1)[-1] if args else "node"
    try:
        check_params_files(args)
    except StartupError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    signal.signal(signal.SIGINT, shutdown.request)
    signal.signal(signal.SIGTERM, shutdown.request)
    discovery_defaults()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as error:  # rclpy raises RCLError for bad --ros-args
        print(f"{program}: error: {str(error).splitlines()[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    node = None
    try:
        node = make_node()
        freeze_startup_objects()
        (spin or spin_events)(node)
    except (StartupError, ValueError, OSError) as error:  # OSError: e.g. an output file it may not write
        print(f"{program}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return getattr(node, "exit_code", 0) if node is not None else 0
