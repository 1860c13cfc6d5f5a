"""A ROS domain held for the length of one run, so parallel runs on one host never share one.

Probing a port (domain_in_use below) alone races: two runs starting together both see a domain
free before either has bound it. An exclusive flock per domain, in a directory every process on
the host sees, closes that window; the kernel drops the lock when its holder dies, even by SIGKILL,
so a crashed run never leaves a domain taken.
"""
from __future__ import annotations

import fcntl
import os
import socket
import tempfile

LOCK_DIRECTORY = os.path.join(tempfile.gettempdir(), "quartercar-ros-domains")
DOMAINS = range(1, 102)  # 0 is everyone's default


class NoFreeDomain(RuntimeError):
    """Every candidate domain is leased or in use; the message says where the leases are."""


def domain_in_use(domain_id: int) -> bool:
    """True if a DDS participant already holds this domain's first unicast discovery port.

    RTPS well-known ports: 7400 + 250 domain + 10 + 2 participant (participant 0).
    """
    port = 7400 + 250 * domain_id + 10
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("", port))
        except OSError:
            return True
    return False


class DomainLease:
    """`with DomainLease() as domain_id:` a domain no other lease on this host holds and no DDS
    participant uses."""

    def __init__(self, domains=DOMAINS, directory: str = LOCK_DIRECTORY):
        self.domains = list(domains)
        self.directory = directory
        self.domain_id: int | None = None
        self._fd: int | None = None

    def acquire(self) -> int:
        os.makedirs(self.directory, exist_ok=True)
        for domain in self.domains:
            fd = os.open(os.path.join(self.directory, f"{domain}.lock"), os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            if domain_in_use(domain):  # someone outside the sweep (a plain `simulate`, a test) has it
                os.close(fd)
                continue
            self._fd, self.domain_id = fd, domain
            return domain
        raise NoFreeDomain(f"no free ROS domain in {self.domains[0]}..{self.domains[-1]} "
                       f"(leases in {self.directory})")

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the only descriptor drops the flock
            self._fd, self.domain_id = None, None

    def __enter__(self) -> int:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
