"""Domain leases in the user's own directory: never another user's lock, never through a symlink."""
import os

import pytest

from quartercar_scenario.domain_lease import DomainLease, NoFreeDomain

DOMAINS = range(180, 184)  # away from the suite's leases, which come from 1..101


def test_the_directory_is_private_and_a_lock_that_cannot_be_opened_is_skipped(tmp_path):
    directory = tmp_path / "leases"
    lease = DomainLease(DOMAINS, str(directory))
    os.mkdir(directory, 0o700)
    os.symlink(tmp_path / "victim", directory / "180.lock")   # planted: must not be followed
    assert lease.acquire() == 181
    assert not (tmp_path / "victim").exists()
    assert oct(os.stat(directory / "181.lock").st_mode & 0o777) == "0o600"
    lease.release()


def test_a_directory_others_can_write_or_a_symlinked_one_is_refused(tmp_path):
    shared = tmp_path / "shared"
    os.mkdir(shared)
    os.chmod(shared, 0o777)
    with pytest.raises(NoFreeDomain, match="only they can write"):
        DomainLease(DOMAINS, str(shared)).acquire()
    os.symlink(tmp_path, tmp_path / "link")
    with pytest.raises(NoFreeDomain, match="not a directory of this user's"):
        DomainLease(DOMAINS, str(tmp_path / "link")).acquire()


def test_a_new_directory_is_made_0700(tmp_path):
    lease = DomainLease(DOMAINS, str(tmp_path / "new"))
    lease.acquire()
    lease.release()
    assert oct(os.stat(tmp_path / "new").st_mode & 0o777) == "0o700"


def test_the_least_recently_used_domain_comes_first(tmp_path):
    """A run that just ended (or was SIGKILLed, its lease never given back) leaves its domain for last: its
    participants may linger in discovery for their 20 s lease."""
    directory = str(tmp_path / "leases")
    first = DomainLease(DOMAINS, directory)
    assert first.acquire() == 180
    first.release()
    second = DomainLease(DOMAINS, directory)
    assert second.acquire() == 181          # not 180, free again but just used
    crashed = DomainLease(DOMAINS, directory)
    assert crashed.acquire() == 182
    crashed._fd = os.close(crashed._fd)     # dies holding it: the lock drops, its stamp is the acquire time
    assert DomainLease(DOMAINS, directory).acquire() == 183
    second.release()
    assert DomainLease(DOMAINS, directory).acquire() == 180   # the oldest stamp
