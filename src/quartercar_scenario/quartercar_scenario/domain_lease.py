"""A ROS domain held for the length of one run, so parallel runs on one host never share one.

Probing a port (domain_in_use below) alone races: two runs starting together both see a domain
free before either has bound it. An exclusive flock per domain, in a directory every process on
the host sees, closes that window; the kernel drops the lock when its holder dies, even by SIGKILL,
so a crashed run never leaves a domain taken.

Domains are tried least recently used first: each lock file holds the time its lease was taken and given
back, so consecutive runs take different domains and a run never starts where a SIGKILLed one's participants
may still linger in discovery (their lease: 20 s), which would count as this run's endpoints.

The directory is the user's own (mode 0700, refused if another user owns it or it is a symlink) and the lock
files are opened without following symlinks: another local user can neither hold every lock nor make us open
their file. Another user's runs are still seen, by the port probe, once their participant exists.
"""
from __future__ import annotations

import fcntl
import os
import socket
import stat
import tempfile
import time

LOCK_DIRECTORY = os.path.join(tempfile.gettempdir(), f"quartercar-ros-domains-{os.getuid()}")
DOMAINS = range(1, 102)  # 0 is everyone's default


class NoFreeDomain(RuntimeError):
    """Every candidate domain is leased or in use; the message says where the leases are."""


def private_directory(path: str) -> str:
    """Create path (0700) or check an existing one: a real directory of ours that nobody else may write."""
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    info = os.lstat(path)
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o022:
        raise NoFreeDomain(f"{path} is not a directory of this user's that only they can write: remove it, "
                           "or set ROS_DOMAIN_ID")
    return path


def domain_in_use(domain_id: int, participant: int = 0) -> bool:
    """True if a DDS participant already holds this domain's unicast discovery port of that participant id.

    RTPS well-known ports: 7400 + 250 domain + 10 + 2 participant.
    """
    port = 7400 + 250 * domain_id + 10 + 2 * participant
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("", port))
        except OSError:
            return True
    return False


PROBED_PARTICIPANTS = 16  # participant ids are handed out from 0; one that left can leave a gap


def participants_on_host(domain_id: int) -> list[int]:
    """The participant ids on this host whose discovery port is held on the domain."""
    return [i for i in range(PROBED_PARTICIPANTS) if domain_in_use(domain_id, i)]


class DomainLease:
    """`with DomainLease() as domain_id:` a domain no other lease on this host holds and no DDS
    participant uses."""

    def __init__(self, domains=DOMAINS, directory: str = LOCK_DIRECTORY):
        self.domains = list(domains)
        self.directory = directory
        self.domain_id: int | None = None
        self._fd: int | None = None

    def acquire(self) -> int:
        private_directory(self.directory)
        for domain in sorted(self.domains, key=self._last_used):
            try:
                fd = os.open(self._path(domain), os.O_CREAT | os.O_RDWR | os.O_NOFOLLOW, 0o600)
            except OSError:  # not ours to open (a symlink, another's file): leave that domain
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            if domain_in_use(domain):  # someone outside the sweep (a plain `simulate`, a test) has it
                os.close(fd)
                continue
            self._fd, self.domain_id = fd, domain
            self._stamp()
            return domain
        raise NoFreeDomain(f"no free ROS domain in {self.domains[0]}..{self.domains[-1]} "
                       f"(leases in {self.directory})")

    def release(self) -> None:
        if self._fd is not None:
            self._stamp()
            os.close(self._fd)  # closing the only descriptor drops the flock
            self._fd, self.domain_id = None, None

    def _path(self, domain: int) -> str:
        return os.path.join(self.directory, f"{domain}.lock")

    def _stamp(self) -> None:
        """Write when this lease was last taken or given back (wall clock: other processes read it)."""
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, f"{time.time():.3f}\n".encode(), 0)

    def _last_used(self, domain: int) -> float:
        """When the domain's lease was last taken or given back; 0 if never; now if unreadable (last)."""
        try:
            fd = os.open(self._path(domain), os.O_RDONLY | os.O_NOFOLLOW)
        except FileNotFoundError:
            return 0.0
        except OSError:
            return time.time()
        try:
            text = os.read(fd, 64).decode("ascii", "replace").strip()
        finally:
            os.close(fd)
        try:
            return float(text) if text else 0.0
        except ValueError:
            return time.time()

    def __enter__(self) -> int:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


MAX_DOMAIN_ID = 232  # the highest ROS_DOMAIN_ID whose Fast DDS ports fit in 16 bits (ROS 2's domain ID guide)


def choose_domain(environ=os.environ, exclude=()) -> tuple[int, str, DomainLease | None]:
    """$ROS_DOMAIN_ID when set, else a free domain in 1..101 (0 is everyone's default), leased.

    The lease is held until released, so two runs that start together on this host, from any session, never
    take the same domain."""
    from quartercar_scenario.run_result import RunError  # noqa: PLC0415 - the error of a run that cannot start

    if environ.get("ROS_DOMAIN_ID", "").strip():
        text = environ["ROS_DOMAIN_ID"].strip()
        if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
            raise RunError(f"ROS_DOMAIN_ID must be an integer 0..{MAX_DOMAIN_ID}, got {environ['ROS_DOMAIN_ID']!r}")
        return int(text), "from $ROS_DOMAIN_ID", None
    lease = DomainLease([d for d in DOMAINS if d not in exclude])
    try:
        return lease.acquire(), "free domain", lease
    except NoFreeDomain as error:
        raise RunError(f"{error}; set ROS_DOMAIN_ID") from None
