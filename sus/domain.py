"""One run per ROS domain on a host: ``sus up``, ``sus bench``, ``sus replay-test`` and a
sweep of the node set claim their domains before they start anything, and take free ones
where their user names none.

Two runs on one domain take each other's messages. The graph shows another run once its
nodes are discovered (sus.nodes.graph), which takes up to a second, so two runs started
together see nothing of each other. A lock file per domain closes that gap on this host.
The processes a run starts (sus.processes.start) inherit its claims, and the kernel releases
a lock once the last process holding it ends, however it ends: a killed run leaves no stale
claim, and nodes that outlive a killed ``sus up`` keep its domain claimed while they run.
Nodes started by hand, and runs on other hosts, are found on the graph instead.
"""

import errno
import fcntl
import os
import re
import stat
import tempfile
from contextlib import ExitStack, contextmanager
from pathlib import Path

#: The folder of the lock files, shared by every user of the host: runs of two users on one
#: domain cross-talk as well.
LOCK_FOLDER = Path(tempfile.gettempdir()) / 'sus-ros-domains'
#: The domains a run is given where its user names none: those ROS 2 advises on Linux, whose
#: ports stay clear of the ephemeral ones.
FREE_DOMAINS = range(0, 102)
#: Fast DDS computes its ports from the domain id: above this they do not exist (ROS 2
#: advises 0-101).
MAX_DOMAIN_ID = 232


#: The descriptors of this process's claims, which the processes it starts inherit.
_held = set()


def parse_domain_id(text):
    """A ROS domain id, 0 to MAX_DOMAIN_ID; ValueError, saying so, for anything else."""
    if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
        raise ValueError(f'{text!r} is not a ROS domain id (0 to {MAX_DOMAIN_ID})')
    return int(text)


def environment_domain_id():
    """ROS_DOMAIN_ID of the environment (0 if unset or empty), checked as
    ``parse_domain_id``."""
    try:
        return parse_domain_id(os.environ.get('ROS_DOMAIN_ID') or '0')
    except ValueError as error:
        raise ValueError(f'ROS_DOMAIN_ID (the environment): {error}') from None


def held_descriptors():
    """The descriptors of the claims this process holds (for Popen's pass_fds)."""
    return tuple(sorted(_held))


class DomainUnavailable(Exception):
    """A ROS domain cannot be claimed: this host's claims cannot be made, or none is free."""


class DomainTaken(DomainUnavailable):
    """Another process holds a ROS domain."""


@contextmanager
def claimed(first, count, program):
    """Hold ``count`` ROS domains from ``first`` on for ``program`` (a name the holder is
    shown by) while the block runs; DomainTaken naming the holder if another process holds
    one. Where ``first`` is None, the first such run of domains in FREE_DOMAINS that can be
    claimed is held. Yields the first domain held."""
    starts = [first] if first is not None else FREE_DOMAINS[:len(FREE_DOMAINS) - count + 1]
    refused = None
    for start in starts:
        with ExitStack() as held:
            try:
                for domain_id in range(start, start + count):
                    _hold(held, _claim(domain_id, program))
            except DomainUnavailable as error:
                if first is not None:
                    raise
                refused = error   # held, or another user's file: the next
                continue
            yield start
            return
    raise DomainUnavailable(f'no {count} ROS domain(s) in a row of {FREE_DOMAINS[0]}-'
                            f'{FREE_DOMAINS[-1]} can be claimed on this host (the last '
                            f'refusal: {refused})')


def _hold(stack, descriptor):
    """Keep ``descriptor`` among this process's claims until ``stack`` closes."""
    _held.add(descriptor)
    stack.callback(os.close, descriptor)
    stack.callback(_held.discard, descriptor)


def _claim(domain_id, program):
    """The descriptor of the lock file of ``domain_id``, locked, with ``program`` and this
    process's id written in it where this user may write it."""
    path = LOCK_FOLDER / f'domain-{domain_id}.lock'
    try:
        descriptor, writable = _open(path.name)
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
                          f'{_holder(holder)}: give this run a domain of its own, or stop '
                          f'that one') from None
    if writable:
        try:
            os.ftruncate(descriptor, 0)
            os.pwrite(descriptor, f'{program} (pid {os.getpid()})'.encode(), 0)
        except OSError:
            pass   # the lock holds without the name (a full disk): a refusal names no one
    return descriptor


def _open(name):
    """(descriptor, writable) of the lock file ``name``, made where it is missing.

    Neither the folder nor the file may be a link, nor the file anything but a plain file:
    in a folder every user writes to, a planted link would have this process truncate the
    file it points to, and a pipe would keep the open waiting for ever. A file is made
    writable by every user (whatever the umask), so that any run may name itself in it; one
    that is not (another user's) is locked read-only.
    """
    flags = os.O_NOFOLLOW | os.O_NONBLOCK
    _make_folder()
    folder = os.open(LOCK_FOLDER, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    try:
        try:
            descriptor, writable = os.open(name, os.O_RDWR | flags, dir_fd=folder), True
        except FileNotFoundError:
            try:
                descriptor = os.open(name, os.O_RDWR | os.O_CREAT | os.O_EXCL | flags, 0o666,
                                     dir_fd=folder)
                os.fchmod(descriptor, 0o666)
                writable = True
            except FileExistsError:   # made by another run meanwhile
                descriptor, writable = os.open(name, os.O_RDWR | flags, dir_fd=folder), True
        except PermissionError:
            descriptor, writable = os.open(name, os.O_RDONLY | flags, dir_fd=folder), False
    finally:
        os.close(folder)
    if not stat.S_ISREG(os.fstat(descriptor).st_mode):
        os.close(descriptor)
        raise OSError(errno.EINVAL, 'not a plain file')
    return descriptor, writable


def _make_folder():
    try:
        LOCK_FOLDER.mkdir()
    except FileExistsError:
        return
    # Open to every user, each keeping its own files, as /tmp is (umask left it narrower).
    LOCK_FOLDER.chmod(0o1777)


def _holder(said):
    """Who holds a claim, from what its lock file ``said`` (``sus up (pid 123)``): the
    processes a claimer started hold it too (sus.processes.start), a few seconds past its
    own end."""
    pid = re.search(r'\(pid (\d+)\)$', said)
    if pid is None:
        return said or 'another process'
    try:
        os.kill(int(pid[1]), 0)
    except ProcessLookupError:
        return f'the processes {said[:pid.start()].rstrip()} started (it ended, pid {pid[1]})'
    except PermissionError:
        pass   # another user's, alive
    return said
