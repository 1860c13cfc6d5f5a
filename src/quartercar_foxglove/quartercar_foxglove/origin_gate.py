"""The bridge's front door: the listening socket clients connect to, which checks each WebSocket handshake's
Origin before relaying the connection, byte for byte, to the foxglove-sdk server.

Why: foxglove-sdk 0.30 accepts every handshake that names its subprotocol and offers no hook on the request, so
any web page open in a local browser could connect to ws://127.0.0.1:8765 and read the run (and set parameters,
where the bridge allows it). A browser always sends the page's Origin; local tools send none. A refused origin
gets HTTP 403 and the bridge logs it, with the option that would allow it.

The SDK's own server listens on loopback behind TLS, with a certificate made at start and known only to this
process (:func:`loopback_credentials`): a browser cannot complete that handshake, so the SDK's port is no way
around the check. (A local process can connect to it, as it can send any Origin: the check is about browsers.)
"""
from __future__ import annotations

import asyncio
import datetime
import ipaddress
import socket
import ssl
import threading

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

HEAD_LIMIT = 16 * 1024   # bytes: a handshake's request line and headers
HEAD_TIMEOUT_S = 10.0    # a client that sends no complete request within this is dropped
PIPE_CHUNK = 256 * 1024
LOOPBACK = "127.0.0.1"


def loopback_credentials() -> tuple[bytes, bytes]:
    """(certificate, PKCS#8 key), PEM: a self-signed P-256 certificate for 127.0.0.1, valid for a week."""
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "quartercar foxglove bridge")])
    now = datetime.datetime.now(datetime.UTC)
    certificate = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
                   .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(minutes=5))
                   .not_valid_after(now + datetime.timedelta(days=7))
                   .add_extension(x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address(LOOPBACK))]),
                                  critical=False)
                   .sign(key, hashes.SHA256()))
    return (certificate.public_bytes(serialization.Encoding.PEM),
            key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                              serialization.NoEncryption()))


def request_origins(head: bytes) -> list[str]:
    """The Origin header values of an HTTP request head (request line and headers)."""
    lines = head.decode("latin-1").split("\r\n")[1:]
    return [value.strip() for name, sep, value in (line.partition(":") for line in lines)
            if sep and name.strip().lower() == "origin"]


def refusal(reason: str) -> bytes:
    body = (reason + "\n").encode()
    return (b"HTTP/1.1 403 Forbidden\r\nContent-Type: text/plain; charset=utf-8\r\nConnection: close\r\n"
            + f"Content-Length: {len(body)}\r\n\r\n".encode() + body)


class OriginGate:
    """Listens on (host, port) from construction on (port 0: a free one, then in .port); relays each allowed
    connection to the TLS server on 127.0.0.1:`inner_port` whose certificate is `inner_certificate`.

    allowed(origin or None) -> bool decides; refused(origin) is told of each refusal (the bridge logs it).
    The connections run on an event loop in a thread of their own."""

    def __init__(self, host: str, port: int, inner_port: int, inner_certificate: bytes, allowed, refused):
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        dualstack = host == "::" and socket.has_dualstack_ipv6()  # every address, IPv4 too
        self._socket = socket.create_server((host, port), family=family, dualstack_ipv6=dualstack)
        self.port = self._socket.getsockname()[1]
        self._inner_port = inner_port
        self._tls = ssl.create_default_context(cadata=inner_certificate.decode())
        self._tls.check_hostname = False  # the certificate itself is pinned: the only one trusted
        self._allowed, self._refused = allowed, refused
        self._loop = asyncio.new_event_loop()
        self._server = None
        started = threading.Event()
        self._thread = threading.Thread(target=self._serve, args=(started,), name="origin-gate", daemon=True)
        self._thread.start()
        started.wait()

    def _serve(self, started: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)
        serving = asyncio.start_server(self._handle, sock=self._socket, limit=HEAD_LIMIT)
        self._server = self._loop.run_until_complete(serving)
        started.set()
        self._loop.run_forever()

    def close(self) -> None:
        def stop():
            self._server.close()
            for task in asyncio.all_tasks(self._loop):
                task.cancel()
            self._loop.stop()
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(stop)
            self._thread.join(5.0)

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HEAD_TIMEOUT_S)
        except (TimeoutError, asyncio.IncompleteReadError, asyncio.LimitOverrunError, ConnectionError):
            writer.close()
            return
        origins = request_origins(head)
        origin = origins[0] if len(origins) == 1 else None
        if len(origins) > 1 or not self._allowed(origin):
            shown = origin if len(origins) == 1 else ", ".join(origins)
            self._refused(shown)
            writer.write(refusal(f"origin {shown} is not allowed to connect to this Foxglove bridge"))
            await self._close(writer)
            return
        try:
            inner_reader, inner_writer = await asyncio.open_connection(LOOPBACK, self._inner_port, ssl=self._tls,
                                                                       server_hostname=LOOPBACK, limit=PIPE_CHUNK)
        except (OSError, ssl.SSLError):
            await self._close(writer)
            return
        inner_writer.write(head)
        pipes = [asyncio.ensure_future(self._pipe(reader, inner_writer)),
                 asyncio.ensure_future(self._pipe(inner_reader, writer))]
        try:
            await asyncio.wait(pipes, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for pipe in pipes:
                pipe.cancel()
            await self._close(inner_writer)
            await self._close(writer)

    @staticmethod
    async def _pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while data := await reader.read(PIPE_CHUNK):
                writer.write(data)
                await writer.drain()
        except (ConnectionError, ssl.SSLError):
            pass

    @staticmethod
    async def _close(writer: asyncio.StreamWriter) -> None:
        try:
            writer.close()
            await asyncio.wait_for(writer.wait_closed(), 1.0)
        except (TimeoutError, OSError, ssl.SSLError):
            pass
