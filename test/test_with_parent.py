"""A node set's processes end with the program that started them, killed or not."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

# A parent that starts a child as sus up starts its nodes, says the child's PID, then waits.
PARENT = textwrap.dedent('''
    import os, sys, time
    from sus.processes import start
    child = start([sys.executable, '-c', 'import time; time.sleep(60)'], dict(os.environ))
    print(child.pid, flush=True)
    time.sleep(60)
''')


def ended_within(pid, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.02)
    return False


def test_a_node_set_started_by_a_killed_program_ends_with_it():
    parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    try:
        time.sleep(0.5)   # the child runs: it did not end by itself
        assert not ended_within(child, 0.0)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        # Not reaped by the test (a grandchild): gone once init reaps it.
        assert ended_within(child, 5.0)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        try:
            os.kill(child, signal.SIGKILL)
        except ProcessLookupError:
            pass


def test_a_command_whose_parent_has_gone_is_not_run(tmp_path):
    marker = tmp_path / 'ran'
    code = subprocess.run([sys.executable, '-m', 'sus.with_parent', '1', sys.executable, '-c',
                           f'open({str(marker)!r}, "w")'], check=False).returncode
    assert code == 1 and not marker.exists()   # PID 1 is not its parent


def test_the_command_runs_in_its_place_with_its_arguments_and_status():
    command = [sys.executable, '-c', 'import sys; print(sys.argv[1:]); sys.exit(3)', 'a b', '--x']
    done = subprocess.run([sys.executable, '-c', textwrap.dedent(f'''
        import os, subprocess, sys
        sys.exit(subprocess.run(['{sys.executable}', '-m', 'sus.with_parent', str(os.getpid()),
                                 *{command!r}]).returncode)
    ''')], capture_output=True, text=True, check=False)
    assert done.returncode == 3 and done.stdout == "['a b', '--x']\n"


def test_a_program_not_found_is_refused_as_popen_refuses_it(tmp_path):
    from sus.processes import start

    with pytest.raises(FileNotFoundError, match='no-such-program'):
        start(['no-such-program'], dict(os.environ))
    gone = subprocess.run([sys.executable, '-m', 'sus.with_parent', str(os.getpid()),
                           str(tmp_path / 'gone')], capture_output=True, text=True, check=False)
    assert gone.returncode == 127
    assert gone.stderr == (f'sus.with_parent: cannot run {tmp_path / "gone"}: '
                           f'No such file or directory\n')


# A parent of many threads (as an rclpy process is) that starts a child noting signals as
# the nodes do; the child writes down what it noted once its parent has gone.
THREADED_PARENT = textwrap.dedent('''
    import os, sys, threading, time
    from sus.processes import start
    for _ in range(8):
        threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
    child = start([sys.executable, '-c', sys.argv[1], sys.argv[2]], dict(os.environ))
    print(child.pid, flush=True)
    time.sleep(60)
''')
NOTING_CHILD = textwrap.dedent('''
    import sys, time
    from sus.nodes.stopping import note_signals, parent_gone, running, signals_received
    note_signals()
    open(sys.argv[1] + '.ready', 'w').close()
    while running():
        time.sleep(0.01)
    time.sleep(0.5)   # the signals of the parent's other threads
    with open(sys.argv[1], 'w') as out:
        out.write(f'{signals_received()} {parent_gone()}')
''')


def test_a_killed_parent_of_many_threads_is_one_hang_up_to_its_node(tmp_path):
    noted = tmp_path / 'noted'
    parent = subprocess.Popen([sys.executable, '-c', THREADED_PARENT, NOTING_CHILD, str(noted)],
                              stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    try:
        ready = tmp_path / 'noted.ready'
        end = time.monotonic() + 30.0
        while not ready.exists() and time.monotonic() < end:
            time.sleep(0.02)
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        assert ended_within(child, 10.0)
        # One stop, not a second signal that would cut a recorder's drain short.
        assert noted.read_text() == '1 True'
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        try:
            os.kill(child, signal.SIGKILL)
        except ProcessLookupError:
            pass
