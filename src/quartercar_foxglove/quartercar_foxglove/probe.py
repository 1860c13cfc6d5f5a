"""A minimal Foxglove WebSocket client over `websockets` (not the foxglove-sdk): for the tests and the bench.

It speaks the protocol as the Foxglove app does (foxglove/ws-protocol docs/spec.md; foxglove-sdk 0.30 servers
select the subprotocol ``foxglove.sdk.v1`` only, the spec's older name ``foxglove.websocket.v1`` gets HTTP 400):
JSON text messages with an ``op``, binary frames with a one-byte opcode, little-endian:

* 0x01 Message Data: uint32 subscription id, uint64 log time [ns], the message (here CDR);
* 0x02 Time: uint64 time [ns].

Synchronous (websockets.sync): recv() with a timeout; advertisements are collected as they come.
"""
from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 0x01, 0x02


@dataclass
class MessageFrame:
    subscription: int
    log_time_ns: int
    payload: bytes


def parse_binary(frame: bytes):
    """A MessageFrame, ('time', ns), or ('other', opcode, bytes)."""
    if frame[0] == MESSAGE_DATA:
        subscription, log_time = struct.unpack_from("<IQ", frame, 1)
        return MessageFrame(subscription, log_time, bytes(frame[13:]))
    if frame[0] == TIME:
        return ("time", struct.unpack_from("<Q", frame, 1)[0])
    return ("other", frame[0], bytes(frame[1:]))


class Probe:
    """One client connection: serverInfo first, then channels (by topic) as advertised."""

    def __init__(self, url: str, timeout: float = 10.0):
        from websockets.sync.client import connect  # noqa: PLC0415 (a test requirement, not the bridge's)

        # Entered by hand: websockets 17 warns about a connection not opened in a with block; close() ends it.
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None).__enter__()
        self.server_info = json.loads(self.ws.recv(timeout=timeout))
        self.channels: dict[str, dict] = {}
        self.subscriptions: dict[int, str] = {}
        self.frames: list = []      # binary frames read while waiting for something else (the newest 10,000)
        self.texts: list[dict] = []  # JSON messages likewise
        self._next_id = 1

    def close(self) -> None:
        self.ws.close()

    def _take(self, timeout: float):
        """The next message, parsed; channels are noted on the way."""
        raw = self.ws.recv(timeout=timeout)
        if isinstance(raw, (bytes, bytearray)):
            return parse_binary(raw)
        msg = json.loads(raw)
        if msg.get("op") == "advertise":
            for channel in msg["channels"]:
                self.channels[channel["topic"]] = channel
        elif msg.get("op") == "unadvertise":
            gone = set(msg["channelIds"])
            self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}
        return msg

    def wait(self, predicate, timeout: float = 10.0, what: str = "a message"):
        """The first message, kept from earlier waits or read now, for which predicate(message) is true.
        TimeoutError after timeout."""
        for kept in (self.frames, self.texts):
            for i, msg in enumerate(kept):
                if predicate(msg):
                    return kept.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no {what} within {timeout:g} s")
            try:
                msg = self._take(left)
            except TimeoutError:
                continue
            if predicate(msg):
                return msg
            kept = self.texts if isinstance(msg, dict) else self.frames
            kept.append(msg)
            del kept[:-10_000]

    def wait_channels(self, topics, timeout: float = 10.0) -> dict[str, dict]:
        if not set(topics) <= set(self.channels):
            self.wait(lambda _: set(topics) <= set(self.channels), timeout, f"advertisement of {sorted(topics)}")
        return {t: self.channels[t] for t in topics}

    def subscribe(self, *topics: str) -> dict[str, int]:
        """Subscribe to advertised topics; {topic: subscription id}."""
        ids = {}
        for topic in topics:
            ids[topic] = self._next_id
            self.subscriptions[self._next_id] = topic
            self._next_id += 1
        self.send({"op": "subscribe", "subscriptions": [{"id": i, "channelId": self.channels[t]["id"]}
                                                         for t, i in ids.items()]})
        return ids

    def unsubscribe(self, *subscription_ids: int) -> None:
        self.send({"op": "unsubscribe", "subscriptionIds": list(subscription_ids)})

    def send(self, msg: dict) -> None:
        self.ws.send(json.dumps(msg))

    def message(self, subscription: int, timeout: float = 10.0) -> MessageFrame:
        return self.wait(lambda m: isinstance(m, MessageFrame) and m.subscription == subscription, timeout,
                         f"message on {self.subscriptions.get(subscription)}")

    def time_ns(self, timeout: float = 10.0) -> int:
        return self.wait(lambda m: isinstance(m, tuple) and m[0] == "time", timeout, "Time frame")[1]

    def parameters(self, op: dict, timeout: float = 10.0) -> list[dict]:
        """Send getParameters/setParameters with a request id; the parameterValues that answers it."""
        request = f"r{self._next_id}"
        self._next_id += 1
        self.send({**op, "id": request})
        answer = self.wait(lambda m: isinstance(m, dict) and m.get("op") == "parameterValues"
                           and m.get("id") == request, timeout, f"parameterValues {request}")
        return answer["parameters"]
