"""A running ``sus up``'s control socket: ``sus switch`` of the same user reaches the run
through it instead of joining the ROS domain.

A new participant takes seconds to discover a running node set well enough to call its
services; ``sus up`` has discovered it already. So ``sus up`` listens on a Unix socket named
after its domain, in a folder only its user can enter (mode 0700, owned by the user, else no
socket is used), and answers requests of processes of that user alone (SO_PEERCRED). A
request and its answer are one JSON object, one line each; a request read whole is first
answered TAKEN, so that a client tells a run that does not take requests (stopped, starved
of CPU) from one carrying a long one out. No rclpy here.
"""

import json
import os
import socket
import stat
import struct
import tempfile
import time
from pathlib import Path

#: The longest a request may be [bytes], and the longest a client may take to connect and
#: send it [s]: the run's loop waits for it.
MAX_REQUEST_BYTES = 64 * 1024
REQUEST_TIMEOUT_S = 0.5
#: The line a request read whole is answered with at once, before its answer.
TAKEN = {'taken': True}


class ControlError(Exception):
    """A request the run could not take, or an answer that is not one."""


def folder():
    """The folder of this user's run sockets; None where it is not this user's alone, or
    the system cannot tell a socket's peer (not Linux)."""
    if not hasattr(socket, 'SO_PEERCRED'):
        return None
    path = Path(tempfile.gettempdir()) / f'sus-{os.getuid()}'
    try:
        path.mkdir(mode=0o700, exist_ok=True)
        info = path.lstat()
    except OSError:
        return None
    private = stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() \
        and not info.st_mode & 0o077
    return path if private else None


def socket_path(domain_id):
    """Where the run on ``domain_id`` listens; None where this user has no private folder."""
    base = folder()
    return None if base is None else base / f'domain-{domain_id}.sock'


class ControlServer:
    """The socket of the run on ``domain_id``; ``serve`` answers what has come.

    Only the process holding the domain's claim (sus.domain) makes one, so a socket file
    already there is a dead run's and is replaced. ``path`` is None where no socket could
    be made: the run goes on without it.
    """

    def __init__(self, domain_id):
        self.path = socket_path(domain_id)
        self._socket = None
        if self.path is None:
            return
        try:
            self.path.unlink(missing_ok=True)
            self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            self._socket.bind(str(self.path))
            self._socket.listen()
            self._socket.setblocking(False)
        except OSError:
            self.close()

    def serve(self, answer):
        """Answer the oldest request waiting, if any, with ``answer(request) -> dict``: one
        a call, so that the run's loop goes on between two. A request from another user is
        closed unanswered; one that is malformed, or that ``answer`` fails on, is answered
        with why: nothing a client sends stops the run."""
        if self._socket is None:
            return
        try:
            connection, _ = self._socket.accept()
        except OSError:   # none waiting, or one that went away
            return
        with connection:
            if _peer_uid(connection) != os.getuid():
                return
            try:
                request = _Lines(connection).read(time.monotonic() + REQUEST_TIMEOUT_S)
                connection.sendall(_line(TAKEN))
                reply = answer(request)
            except OSError:
                return   # the client went away, or sent too slowly
            except Exception as error:   # said to the client: the run goes on
                reply = {'error': str(error) or type(error).__name__}
            try:
                connection.sendall(_line(reply))
            except OSError:
                pass

    def close(self):
        if self._socket is not None:
            self._socket.close()
            self._socket = None
            if self.path is not None:
                self.path.unlink(missing_ok=True)


def request(domain_id, message, timeout_s, taken_s=REQUEST_TIMEOUT_S):
    """The answer (a dict) of the run on ``domain_id`` to ``message``, None where no run
    listens there (or its socket cannot be reached); ControlError if the run has not taken
    it within ``taken_s``, or its answer has not come within ``timeout_s`` more (a run that
    ends meanwhile closes the socket at once)."""
    path = socket_path(domain_id)
    if path is None:
        return None
    client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    with client:
        client.settimeout(REQUEST_TIMEOUT_S)
        try:
            client.connect(str(path))
        except OSError:   # none there, a dead run's file, a path too long
            return None
        lines = _Lines(client)
        try:
            client.sendall(_line(message))
            try:
                first = lines.read(time.monotonic() + taken_s)
            except OSError as error:
                raise ControlError(f'not taken within {taken_s:g} s ({error}): its sus up is '
                                   f'stopped, or starved of CPU') from None
            return first if first != TAKEN else lines.read(time.monotonic() + timeout_s)
        except (OSError, ControlError) as error:
            raise ControlError(f'the run on ROS domain {domain_id} did not answer: '
                               f'{error}') from None


def _line(value):
    return json.dumps(value).encode() + b'\n'


class _Lines:
    """The JSON objects a ``connection`` sends, one a line."""

    def __init__(self, connection):
        self.connection = connection
        self.data = b''

    def read(self, deadline):
        """The next object, by ``deadline`` (time.monotonic()); TimeoutError after it."""
        while b'\n' not in self.data:
            self.connection.settimeout(max(deadline - time.monotonic(), 1e-3))
            chunk = self.connection.recv(4096)
            if not chunk:
                break
            self.data += chunk
            if len(self.data) > MAX_REQUEST_BYTES:
                raise ControlError(f'more than {MAX_REQUEST_BYTES} bytes')
        line, _, self.data = self.data.partition(b'\n')
        try:
            value = json.loads(line)
        except (ValueError, RecursionError):
            raise ControlError('not a JSON line') from None
        if not isinstance(value, dict):
            raise ControlError('not a JSON object')
        return value


def _peer_uid(connection):
    """The user id of the process at the other end of a Unix socket (Linux)."""
    credentials = connection.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                        struct.calcsize('3i'))
    return struct.unpack('3i', credentials)[1]
