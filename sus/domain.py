"""One run per ROS domain on a host: ``sus up``, ``sus bench``, ``sus replay-test`` and a
sweep of the node set claim their domains before they start anything, and take free ones
where their user names none.

Two runs on one domain take each other's messages. The graph shows another run once its
nodes are discovered (sus.nodes.graph), which takes up to a second, so two runs started
together see nothing of each other. A lock file per domain closes that gap on this host.
The kernel releases a lock when its process ends, however it ends: a killed run leaves no
stale claim. Nodes started by hand, and runs on other hosts, are still found on the graph.
"""

import errno
import fcntl
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

#: The folder of the lock files, shared by every user of the host: runs of two users on one
#: domain cross-talk as well.
LOCK_FOLDER = Path(tempfile.gettempdir()) / 'sus-ros-domains'
#: The domains a run is given where its user names none: those ROS 2 advises on Linux, whose
#: ports stay clear of the ephemeral ones.
FREE_DOMAINS = range(0, 102)


class DomainUnavailable(Exception):
    """A ROS domain cannot be claimed: this host's claims cannot be made, or none is free."""


class DomainTaken(DomainUnavailable):
    """Another process holds a ROS domain."""


@contextmanager
def claimed(first, count, program):
    """Hold ``count`` ROS domains from ``first`` on for ``program`` (a name the holder is
    shown by) while the block runs; DomainTaken naming the holder if another process holds
    one. Where ``first`` is None, the first such run of free domains in FREE_DOMAINS is
    held. Yields the first domain held."""
    starts = [first] if first is not None else FREE_DOMAINS[:len(FREE_DOMAINS) - count + 1]
    for start in starts:
        held = []
        try:
            for domain_id in range(start, start + count):
                held.append(_claim(domain_id, program))
        except DomainTaken:
            for descriptor in held:
                os.close(descriptor)
            if first is not None:
                raise
            continue
        try:
            yield start
        finally:
            for descriptor in held:
                os.close(descriptor)
        return
    raise DomainUnavailable(f'no {count} ROS domain(s) in a row of '
                            f'{FREE_DOMAINS[0]}-{FREE_DOMAINS[-1]} are free on this host')


def _claim(domain_id, program):
    path = LOCK_FOLDER / f'domain-{domain_id}.lock'
    # Neither the folder nor the file may be a link: in a folder every user writes to, a
    # link planted there would have this process truncate the file it points to.
    no_link = os.O_NOFOLLOW
    try:
        _make_folder()
        folder = os.open(LOCK_FOLDER, os.O_RDONLY | os.O_DIRECTORY | no_link)
        try:
            descriptor = os.open(path.name, os.O_RDWR | os.O_CREAT | no_link, 0o666,
                                 dir_fd=folder)
            writable = True
        except PermissionError:   # another user's file: a read-only one locks as well
            descriptor = os.open(path.name, os.O_RDONLY | no_link, dir_fd=folder)
            writable = False
        finally:
            os.close(folder)
    except OSError as error:
        raise DomainUnavailable(f'cannot claim ROS domain {domain_id}: {path}: '
                                f'{error.strerror}') from None
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as error:
        holder = os.pread(descriptor, 200, 0).decode(errors='replace').strip()
        os.close(descriptor)
        if error.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
            raise DomainUnavailable(f'cannot claim ROS domain {domain_id}: {path}: '
                                    f'{error.strerror}') from None
        raise DomainTaken(f'ROS domain {domain_id} is taken on this host by '
                          f'{holder or "another process"}: give this run a --domain-id of '
                          f'its own, or stop that one') from None
    if writable:
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, f'{program} (pid {os.getpid()})'.encode(), 0)
    return descriptor


def _make_folder():
    try:
        LOCK_FOLDER.mkdir()
    except FileExistsError:
        return
    # Open to every user, each keeping its own files, as /tmp is (umask left it narrower).
    LOCK_FOLDER.chmod(0o1777)
