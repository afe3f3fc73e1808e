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
    """Whether ``pid`` ends within ``timeout_s``: gone, or a zombie (ended, not reaped yet by
    init, which may take its time)."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            with open(f'/proc/{pid}/stat') as stat:
                if stat.read().rpartition(')')[2].split()[0] == 'Z':
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.02)
    return False


def kill_left_over(parent, child):
    """Kill what a test's parent and its grandchild left running."""
    if parent.poll() is None:
        parent.kill()
        parent.wait()
    try:
        os.kill(child, signal.SIGKILL)
    except ProcessLookupError:
        pass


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
        kill_left_over(parent, child)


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
        kill_left_over(parent, child)


# A child that says it is ready, then which signal ended it: SIGINT and SIGTERM are noted,
# as sus's nodes note them, or ignored (a process that will not stop).
SIGNALLED_CHILD = textwrap.dedent('''
    import signal, sys, time
    def note(number, frame):
        print(number, flush=True)
        sys.exit(0)
    handler = signal.SIG_IGN if sys.argv[1] == 'ignore' else note
    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    print('ready', flush=True)
    time.sleep(60)
''')


def signalled_child(how='note'):
    from sus.processes import start

    child = start([sys.executable, '-c', SIGNALLED_CHILD, how], dict(os.environ),
                  stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == 'ready\n'
    return child


def test_a_hang_up_ignored_by_nohup_stays_ignored():
    # `nohup sus up ...` then logging out stopped the run: its SIGHUP was noted as a stop.
    code = ('import os, signal\n'
            'signal.signal(signal.SIGHUP, signal.SIG_IGN)\n'
            'from sus.nodes.stopping import note_signals, signals_received\n'
            'note_signals()\n'
            'os.kill(os.getpid(), signal.SIGHUP)\n'
            'os.kill(os.getpid(), signal.SIGINT)\n'
            'print(signals_received(), signal.getsignal(signal.SIGHUP) == signal.SIG_IGN)\n')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=30)
    assert result.stdout == '1 True\n', result.stderr


def test_a_process_that_has_run_a_while_gets_sigint_one_starting_sigterm(monkeypatch):
    from sus import processes

    starting = signalled_child()
    assert processes.stop({'starting': starting}) == {'starting': 0}
    assert starting.stdout.read() == f'{signal.SIGTERM}\n'
    monkeypatch.setattr(processes, 'STARTING_S', 0.0)   # as one started long ago
    running = signalled_child()
    assert processes.stop({'running': running}) == {'running': 0}
    assert running.stdout.read() == f'{signal.SIGINT}\n'


def test_a_process_stopped_in_cpythons_start_up_ends_without_a_word():
    from sus.processes import start, stop

    # A SIGINT there was "Fatal Python error: init_import_site" and a traceback, exit 1.
    for delay_s in (0.0, 0.03, 0.06, 0.1, 0.15):
        child = start([sys.executable, '-c', 'import time; time.sleep(60)'], dict(os.environ),
                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(delay_s)
        assert stop({'child': child}) == {'child': -signal.SIGTERM}
        assert child.stdout.read() == ''


def test_a_stopped_process_is_woken_to_take_its_stop(monkeypatch):
    from sus import processes

    monkeypatch.setattr(processes, 'STARTING_S', 0.0, raising=False)
    child = signalled_child()
    os.kill(child.pid, signal.SIGSTOP)   # as a recorder stopped (SIGSTOP) is
    started = time.monotonic()
    # It was left stopped, and killed once the timeout had passed.
    assert processes.stop({'child': child}, timeout_s=5.0) == {'child': 0}
    assert time.monotonic() - started < 3.0
    assert child.stdout.read() == f'{signal.SIGINT}\n'


def test_a_long_stop_is_said_and_a_ctrl_c_kills_what_is_left(monkeypatch, capsys):
    from sus import processes

    monkeypatch.setattr(processes, 'STOP_NOTICE_S', 0.2)
    child = signalled_child('ignore')
    ctrl_c_s = time.monotonic() + 0.6
    codes = processes.stop({'recorder': child}, timeout_s=30.0, program='sus up',
                           interrupted=lambda: time.monotonic() > ctrl_c_s)
    assert codes == {'recorder': -signal.SIGKILL}
    assert time.monotonic() - ctrl_c_s < 2.0
    assert capsys.readouterr().err.splitlines() == [
        'sus up: waiting for the recorder to end, 30 s at most (Ctrl-C kills it)',
        'sus up: killing the recorder (Ctrl-C)']


def test_a_ctrl_c_that_raises_kills_what_is_left_and_is_raised_again(capsys):
    from sus import processes

    # sus bench lets a Ctrl-C raise KeyboardInterrupt, here in the wait between two looks.
    children = {'road': signalled_child('ignore'), 'plant': signalled_child('ignore')}

    def ctrl_c(seconds):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        processes.stop(children, program='sus bench', spin=ctrl_c)
    assert {name: child.returncode for name, child in children.items()} == \
        {'road': -signal.SIGKILL, 'plant': -signal.SIGKILL}
    assert capsys.readouterr().err == 'sus bench: killing the road and the plant (Ctrl-C)\n'


# A wrapper (as ros2 run is) that starts its child in its session, says the child's PID and
# ends on SIGTERM without waiting for it.
WRAPPER = textwrap.dedent('''
    import subprocess, sys, time
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])
    print(child.pid, flush=True)
    time.sleep(60)
''')


def test_what_a_stopped_process_leaves_of_its_session_is_killed():
    from sus.processes import start, stop

    wrapper = start([sys.executable, '-c', WRAPPER], dict(os.environ), stdout=subprocess.PIPE,
                    text=True)
    child = int(wrapper.stdout.readline())
    try:
        assert stop({'wrapper': wrapper}) == {'wrapper': -signal.SIGTERM}
        assert ended_within(child, 5.0)
    finally:
        try:
            os.kill(child, signal.SIGKILL)
        except ProcessLookupError:
            pass


# A program as a sus node is: its imports, then (sus.nodes.main.run_node) released() before
# it joins the graph.
HELD = 'from sus.processes import released; print("imported", flush=True); ' \
       'print(released(), flush=True)'


def test_a_process_started_held_goes_on_once_released_only():
    from sus.processes import release, start

    child = start([sys.executable, '-c', HELD], dict(os.environ), held=True,
                  stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == 'imported\n'
    time.sleep(0.3)
    assert child.poll() is None   # held
    release(child)
    release(child)   # once is all it takes
    assert child.stdout.readline() == 'True\n'
    assert child.wait(timeout=30) == 0


def test_a_process_held_by_a_run_called_off_ends_quietly_by_itself():
    from sus.processes import start, stop

    child = start([sys.executable, '-c', HELD], dict(os.environ), held=True,
                  stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == 'imported\n'
    # Its hold closed, then SIGTERM (it started just now): whichever it takes first, the
    # signal perhaps as it writes.
    status = stop({'child': child})['child']
    output = child.stdout.read()
    assert (status == 0 and output == 'False\n'
            or status == -signal.SIGTERM and 'False\n'.startswith(output)), (status, output)


def test_a_process_held_by_a_killed_program_ends_quietly_by_itself():
    program = textwrap.dedent(f'''
        import os, sys, time
        from sus.processes import start
        child = start([sys.executable, '-c', {HELD!r}], dict(os.environ), held=True)
        time.sleep(60)
    ''')
    parent = subprocess.Popen([sys.executable, '-c', program], stdout=subprocess.PIPE,
                              text=True)
    assert parent.stdout.readline() == 'imported\n'
    parent.kill()
    parent.wait()
    # Its pipe closed with the program, which never released it (and SIGHUP, sus.with_parent).
    assert parent.stdout.read() in ('False\n', '')


def test_a_process_not_held_goes_on_at_once():
    result = subprocess.run([sys.executable, '-c', HELD], capture_output=True, text=True,
                            timeout=30)
    assert result.stdout == 'imported\nTrue\n'
