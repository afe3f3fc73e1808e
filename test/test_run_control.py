"""The run's control socket (sus.run_control): one JSON line each way, this user only."""

import os
import socket
import threading
import time

import pytest

from sus import run_control

DOMAIN_ID = 7


@pytest.fixture(autouse=True)
def private_tmp(tmp_path, monkeypatch):
    monkeypatch.setattr(run_control.tempfile, 'gettempdir', lambda: str(tmp_path))
    return tmp_path


def served(server, answer, send):
    """What ``send()`` (run in a thread) returned, ``server`` serving with ``answer``."""
    result = {}
    client = threading.Thread(target=lambda: result.update(value=send()), daemon=True)
    client.start()
    while client.is_alive():
        server.serve(answer)
        client.join(0.01)
    return result['value']


def test_a_request_is_answered_by_the_run_on_its_domain():
    server = run_control.ControlServer(DOMAIN_ID)
    try:
        assert run_control.request(DOMAIN_ID + 1, {}, 1.0) is None   # no run there
        answer = served(server, lambda request: {'echo': request},
                        lambda: run_control.request(DOMAIN_ID, {'switch': {'to': 'b'}}, 5.0))
        assert answer == {'echo': {'switch': {'to': 'b'}}}
    finally:
        server.close()
    assert not server.path.exists()
    assert run_control.request(DOMAIN_ID, {}, 1.0) is None   # a run that ended


def test_what_is_no_request_is_answered_with_why():
    server = run_control.ControlServer(DOMAIN_ID)

    def send(data):
        def raw():
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
                client.connect(str(server.path))
                client.sendall(data)
                client.shutdown(socket.SHUT_WR)
                return b''.join(iter(lambda: client.recv(4096), b''))
        return served(server, lambda request: {'ok': True}, raw)

    try:
        assert send(b'[1, 2]\n') == b'{"error": "not a JSON object"}\n'
        assert send(b'{"to": \n') == b'{"error": "not a JSON line"}\n'
        big = b'{"a": "' + b'x' * run_control.MAX_REQUEST_BYTES + b'"}\n'
        assert send(big) == (b'{"error": "more than %d bytes"}\n'
                             % run_control.MAX_REQUEST_BYTES)
        assert send(b'[' * 60_000 + b'\n') == b'{"error": "not a JSON line"}\n'
        # The server still serves: a request taken, then answered.
        assert send(b'{}\n') == b'{"taken": true}\n{"ok": true}\n'
    finally:
        server.close()


def test_a_run_that_does_not_take_a_request_is_given_up_on_soon():
    # Its sus up stopped (SIGSTOP): sus switch --timeout 5 waited for the longest a switch
    # may take, 58 s.
    server = run_control.ControlServer(DOMAIN_ID)
    try:
        started = time.monotonic()
        with pytest.raises(run_control.ControlError) as given_up:
            run_control.request(DOMAIN_ID, {}, 60.0, taken_s=0.3)   # never served
        assert time.monotonic() - started < 5.0
        assert str(given_up.value) == (
            f'the run on ROS domain {DOMAIN_ID} did not answer: not taken within 0.3 s (timed '
            f'out): its sus up is stopped, or starved of CPU')
        # Taken, it is waited for as long as the answer may take.
        answer = served(server, lambda request: time.sleep(1.0) or {'ok': True},
                        lambda: run_control.request(DOMAIN_ID, {}, 5.0, taken_s=0.3))
        assert answer == {'ok': True}
    finally:
        server.close()


def test_an_answer_that_fails_is_said_and_the_run_goes_on():
    server = run_control.ControlServer(DOMAIN_ID)

    def fails(request):
        raise ValueError('topic name is invalid')

    try:
        answer = served(server, fails, lambda: run_control.request(DOMAIN_ID, {}, 5.0))
        assert answer == {'error': 'topic name is invalid'}
    finally:
        server.close()


def test_a_client_that_sends_nothing_holds_the_run_for_the_request_timeout_at_most():
    server = run_control.ControlServer(DOMAIN_ID)
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
            client.connect(str(server.path))
            client.sendall(b'{"to"')   # and no more
            started = time.monotonic()
            server.serve(lambda request: pytest.fail('answered'))
            assert time.monotonic() - started < 10 * run_control.REQUEST_TIMEOUT_S
            assert client.recv(4096) == b''   # closed unanswered
    finally:
        server.close()


def test_another_users_request_is_not_answered(monkeypatch):
    server = run_control.ControlServer(DOMAIN_ID)
    try:
        real_uid = os.getuid()
        # The server takes the peer for another user: it closes unanswered.
        monkeypatch.setattr(run_control.os, 'getuid', lambda: real_uid + 1)
        path = str(server.path)

        def ask():
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
                client.connect(path)
                try:
                    client.sendall(b'{}\n')
                    return client.recv(4096)
                except (BrokenPipeError, ConnectionResetError):   # closed, the request unread
                    return b''
        assert served(server, lambda request: pytest.fail('answered'), ask) == b''
    finally:
        monkeypatch.undo()
        server.close()


@pytest.mark.parametrize('shared', ['mode', 'symlink'])
def test_no_socket_where_the_folder_is_not_this_users_alone(private_tmp, shared):
    folder = private_tmp / f'sus-{os.getuid()}'
    if shared == 'mode':
        folder.mkdir(mode=0o755)
        folder.chmod(0o755)
    else:
        (private_tmp / 'elsewhere').mkdir(mode=0o700)
        folder.symlink_to(private_tmp / 'elsewhere')
    assert run_control.socket_path(DOMAIN_ID) is None
    server = run_control.ControlServer(DOMAIN_ID)
    assert server.path is None
    server.serve(lambda request: pytest.fail('served'))   # the run goes on without one
    server.close()
    assert run_control.request(DOMAIN_ID, {}, 1.0) is None
