"""Take a raw sample together with the GID of the publisher that wrote it.

Why: rclpy's take (7.1) hands over the sample info's timestamps and sequence numbers but not its
``publisher_gid``, and that GID is the only thing that tells the run's own publisher from a stranger's on
the same topic (a node name in a message, or the node's name in the graph, anyone can copy). rcl's own
``rcl_take_serialized_message`` fills the whole ``rmw_message_info_t``, so this calls it through ctypes on
the rcl library rclpy loaded, with the subscription's rcl handle (``handle.pointer``).

Where the library or its symbols are missing (another build of rclpy), ``origin_known()`` is False and
``take_with_origin`` falls back to rclpy's take, with ``publisher_gid`` None: every sample is then accepted.
"""
from __future__ import annotations

import ctypes

RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401
UNSUPPORTED_SEQUENCE = 2**64 - 1
GID_SIZE = 16  # RMW_GID_STORAGE_SIZE (rmw 7, Jazzy); TopicEndpointInfo.endpoint_gid has as many
BUFFER_BYTES = 4096  # the first capacity of the take buffer; rmw grows it for a larger sample


class _Allocator(ctypes.Structure):
    _fields_ = [("allocate", ctypes.c_void_p), ("deallocate", ctypes.c_void_p), ("reallocate", ctypes.c_void_p),
                ("zero_allocate", ctypes.c_void_p), ("state", ctypes.c_void_p)]


class _SerializedMessage(ctypes.Structure):  # rcutils_uint8_array_t
    _fields_ = [("buffer", ctypes.c_void_p), ("buffer_length", ctypes.c_size_t),
                ("buffer_capacity", ctypes.c_size_t), ("allocator", _Allocator)]


class _MessageInfo(ctypes.Structure):  # rmw_message_info_t (rmw 7)
    _fields_ = [("source_timestamp", ctypes.c_int64), ("received_timestamp", ctypes.c_int64),
                ("publication_sequence_number", ctypes.c_uint64), ("reception_sequence_number", ctypes.c_uint64),
                ("implementation_identifier", ctypes.c_char_p), ("gid", ctypes.c_uint8 * GID_SIZE),
                ("from_intra_process", ctypes.c_bool),
                ("_spare", ctypes.c_uint8 * 64)]  # room should a later rmw add a field


def _library_path(name: str) -> str | None:
    """The path of a shared library this process has loaded (rclpy loads rcl's)."""
    try:
        with open("/proc/self/maps", encoding="ascii", errors="replace") as maps:
            for line in maps:
                path = line.rstrip().rsplit(" ", 1)[-1]
                if path.endswith("/" + name):
                    return path
    except OSError:
        pass
    return None


class _Rcl:
    def __init__(self):
        import rclpy.impl.implementation_singleton  # noqa: F401, PLC0415 (loads librcl)

        rcl = ctypes.CDLL(_library_path("librcl.so") or "librcl.so")
        rcutils = ctypes.CDLL(_library_path("librcutils.so") or "librcutils.so")
        self.take = rcl.rcl_take_serialized_message
        self.take.argtypes = [ctypes.c_void_p, ctypes.POINTER(_SerializedMessage), ctypes.POINTER(_MessageInfo),
                              ctypes.c_void_p]
        self.take.restype = ctypes.c_int
        default_allocator = rcutils.rcutils_get_default_allocator
        default_allocator.restype = _Allocator
        init = rcutils.rcutils_uint8_array_init
        init.argtypes = [ctypes.POINTER(_SerializedMessage), ctypes.c_size_t, ctypes.POINTER(_Allocator)]
        init.restype = ctypes.c_int
        self.message = _SerializedMessage()
        allocator = default_allocator()
        if init(ctypes.byref(self.message), BUFFER_BYTES, ctypes.byref(allocator)) != RCL_RET_OK:
            raise OSError("rcutils_uint8_array_init failed")
        self.info = _MessageInfo()


_rcl: _Rcl | None = None
_unavailable = False


def _load() -> _Rcl | None:
    global _rcl, _unavailable
    if _rcl is None and not _unavailable:
        try:
            _rcl = _Rcl()
        except (OSError, AttributeError):
            _unavailable = True
    return _rcl


def origin_known() -> bool:
    """Whether take_with_origin can tell who published a sample (rcl found through ctypes)."""
    return _load() is not None


def take_with_origin(subscription):
    """(CDR bytes, info) of the oldest sample waiting in a raw subscription's reader, or None.

    info is the dict rclpy's take gives (source_timestamp, received_timestamp, publication_sequence_number,
    reception_sequence_number) plus ``publisher_gid``: bytes, comparable with ``endpoint_gid(info)`` of the
    graph's TopicEndpointInfo (None where rcl is not reachable). Not thread-safe: one take buffer per process,
    and the nodes that take are each served by one thread."""
    rcl = _load()
    handle = subscription.handle
    if rcl is None:
        with handle:
            got = handle.take_message(subscription.msg_type, True)
        if got is not None:
            got[1]["publisher_gid"] = None
        return got
    message, info = rcl.message, rcl.info
    with handle:
        ret = rcl.take(handle.pointer, ctypes.byref(message), ctypes.byref(info), None)
    if ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
        return None
    if ret != RCL_RET_OK:
        raise RuntimeError(f"rcl_take_serialized_message on {subscription.topic_name} failed ({ret})")
    return ctypes.string_at(message.buffer, message.buffer_length), {
        "source_timestamp": info.source_timestamp, "received_timestamp": info.received_timestamp,
        "publication_sequence_number": _sequence(info.publication_sequence_number),
        "reception_sequence_number": _sequence(info.reception_sequence_number), "publisher_gid": bytes(info.gid)}


def _sequence(number: int) -> int | None:
    """None for RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED, as rclpy gives it."""
    return None if number == UNSUPPORTED_SEQUENCE else number


class _Gid(ctypes.Structure):  # rmw_gid_t
    _fields_ = [("implementation_identifier", ctypes.c_char_p), ("data", ctypes.c_uint8 * GID_SIZE),
                ("_spare", ctypes.c_uint8 * 16)]


def publisher_gid(publisher) -> bytes | None:
    """The GID of one of this process's publishers (an rclpy Publisher), as the graph shows it; None where rcl
    is not reachable."""
    if _load() is None:
        return None
    # The RMW rclpy loaded: rmw_implementation where it dispatches, or the one it links directly (the wheels').
    path = next(filter(None, map(_library_path, ("librmw_implementation.so", "librmw_fastrtps_cpp.so"))), None)
    if path is None:
        return None
    rmw, rcl = ctypes.CDLL(path), ctypes.CDLL(_library_path("librcl.so") or "librcl.so")
    rcl.rcl_publisher_get_rmw_handle.argtypes = [ctypes.c_void_p]
    rcl.rcl_publisher_get_rmw_handle.restype = ctypes.c_void_p
    rmw.rmw_get_gid_for_publisher.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Gid)]
    rmw.rmw_get_gid_for_publisher.restype = ctypes.c_int
    gid = _Gid()
    with publisher.handle:
        handle = rcl.rcl_publisher_get_rmw_handle(publisher.handle.pointer)
        if not handle or rmw.rmw_get_gid_for_publisher(handle, ctypes.byref(gid)) != RCL_RET_OK:
            return None
    return bytes(gid.data)


def endpoint_gid(endpoint_info) -> bytes:
    """The GID of a graph endpoint (rclpy's TopicEndpointInfo), as take_with_origin gives a sample's."""
    return bytes(endpoint_info.endpoint_gid[:GID_SIZE])
