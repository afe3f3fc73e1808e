"""How a node ends: destroyed, it leaves the DDS graph at once (its participant goes with
it, not at exit), and a node that hangs while it ends exits anyway, saying where.

A participant left to the process's exit was deleted by Fast DDS while its listener thread
still ran, and glibc aborted the process on a corrupted heap now and then.
"""

import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest
from node_processes import ros_environment

DOMAIN_ID = 189
HANG_DOMAIN_ID = 143
PATIENCE_S = 10.0


def node_names(observer):
    return {name for name, _ in observer.get_node_names_and_namespaces()}


def wait_for(condition, timeout_s, executor):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def controller(argv):
    from sus.nodes.controller import ControllerNode

    node = ControllerNode([*argv, '-p', 'law:=passive'])
    node.start()   # configured and active: its publisher and subscriptions exist
    return node


def plant(argv):
    from sus.nodes.plant import PlantNode

    return PlantNode(argv)


@pytest.mark.parametrize('make_node', [controller, plant])
def test_a_destroyed_node_leaves_the_graph(make_node):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    argv = ['node', '--ros-args', '-r', '__node:=doomed', '-p', 'realtime_priority:=0']
    observed = rclpy.Context()
    rclpy.init(context=observed, domain_id=DOMAIN_ID)
    rclpy.init(args=argv, domain_id=DOMAIN_ID)
    observer = rclpy.create_node('observer', context=observed)
    executor = SingleThreadedExecutor(context=observed)
    executor.add_node(observer)
    try:
        node = make_node(argv)
        assert wait_for(lambda: 'doomed' in node_names(observer), PATIENCE_S, executor), \
            'the node never appeared in the graph'
        node.destroy_node()
        assert wait_for(lambda: 'doomed' not in node_names(observer), PATIENCE_S, executor), \
            f'the node was still in the graph {PATIENCE_S:g} s after destroy_node()'
    finally:
        rclpy.try_shutdown()
        executor.shutdown()
        observer.destroy_node()
        rclpy.try_shutdown(context=observed)


# A node whose destroy_node() never returns, ended as every node is (run_node).
STUCK_NODE = textwrap.dedent("""
    import sys
    import time

    from rclpy.node import Node

    from sus.nodes.interface import Publications
    from sus.nodes.main import run_node

    class StuckNode(Node):
        def __init__(self, argv):
            super().__init__('stuck')
            self.publications = Publications(self, patience_s=1.0)

        def destroy_node(self):
            time.sleep(600.0)

    sys.exit(run_node('stuck', StuckNode, lambda node, executor: None))
""")


def test_a_node_hanging_as_it_ends_exits_and_says_where():
    started = time.monotonic()
    ended = subprocess.run([sys.executable, '-c', STUCK_NODE], capture_output=True, text=True,
                           env=ros_environment(HANG_DOMAIN_ID), timeout=60.0)
    elapsed = time.monotonic() - started
    assert ended.returncode == 1, ended.stdout + ended.stderr
    assert 'in destroy_node' in ended.stderr and 'in run_node' in ended.stderr, ended.stderr
    # The patience (1 s) and the margin, not the 600 s of the hang.
    assert elapsed < 30.0


# Interrupted while it starts: a Ctrl-C to sus up during its start-up reaches its nodes in
# their imports (rclpy, numpy, numba: most of a second), where a KeyboardInterrupt printed
# its traceback (or, within rclpy's C extension, an ImportError saying it is not installed).
# SIGTERM there has its default action: the node ends at once, without a word.
INTERRUPT_DOMAIN_ID = 126
#: The first import of ``python -m sus.nodes.<node>`` past its entry (sus.nodes.entry, which
#: quiets SIGINT); before it, CPython and runpy start (site: some 25 ms, more under load),
#: where nothing of sus runs yet.
PAST_THE_ENTRY = 'past the entry'


def start_interrupted_node(node, tmp_path):
    """``python -m sus.nodes.<node>``, its imports told on stderr (-X importtime), SIGINT at
    its default (a background job of a shell script would have it ignored)."""
    def default_sigint():
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    return subprocess.Popen([sys.executable, '-X', 'importtime', '-m', f'sus.nodes.{node}',
                             '--ros-args', '-p', 'realtime_priority:=0'],
                            env=ros_environment(INTERRUPT_DOMAIN_ID), cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=default_sigint)


def wait_for_import(process, module):
    """The stderr of ``process`` up to the line saying ``module`` is imported
    (PAST_THE_ENTRY: the first after sus.nodes.entry's)."""
    lines, entered = [], False
    for line in process.stderr:
        lines.append(line)
        imported = line.rsplit('|', 1)[-1].strip()
        if module == PAST_THE_ENTRY:
            if entered:
                return ''.join(lines)
            entered = imported == 'sus.nodes.entry'
        elif imported == module:
            return ''.join(lines)
    raise AssertionError(f'{module} was never imported:\n{"".join(lines)}')


def interrupt(process, number, module, after_s=0.0):
    """What ``process`` told on stderr, sent ``number`` ``after_s`` past ``module``'s import
    (killed if that import has not come within PATIENCE_S)."""
    never = threading.Timer(PATIENCE_S, process.kill)
    never.start()
    try:
        told = wait_for_import(process, module)
        never.cancel()
        time.sleep(after_s)
        process.send_signal(number)
        return told + process.communicate(timeout=30)[1]
    finally:
        never.cancel()
        if process.poll() is None:
            process.kill()
            process.wait()


@pytest.mark.parametrize('node, module, number', [
    ('plant', PAST_THE_ENTRY, signal.SIGINT),
    ('plant', 'rclpy.node', signal.SIGINT),
    ('plant', 'rpyutils', signal.SIGINT),   # then rclpy's C extension: 0.1 s
    ('plant', 'numba', signal.SIGINT),
    ('road', PAST_THE_ENTRY, signal.SIGINT),
    ('controller', 'sus_controller', signal.SIGINT),
    ('recorder', PAST_THE_ENTRY, signal.SIGINT),
    ('recorder', 'rclpy.node', signal.SIGINT),
    ('plant', 'rclpy.node', signal.SIGTERM),
], ids=lambda value: value.name if isinstance(value, signal.Signals) else None)
def test_a_node_interrupted_in_its_imports_ends_quietly(tmp_path, node, module, number):
    process = start_interrupted_node(node, tmp_path)
    told = interrupt(process, number, module)
    # Killed by the signal, as a Python program a Ctrl-C stops is (130 in a shell; 143).
    assert process.returncode == -number, told
    # Nothing told but the imports.
    assert all(line.startswith('import time:') for line in told.splitlines()), told


@pytest.mark.parametrize('after_s', [0.05, 0.2, 0.5, 1.0])
def test_a_node_interrupted_at_any_point_of_its_start_up_ends_quietly(tmp_path, after_s):
    process = start_interrupted_node('plant', tmp_path)
    told = interrupt(process, signal.SIGINT, PAST_THE_ENTRY, after_s)
    # Killed by SIGINT in its imports; once it notes signals (run_node), it stops as at any
    # time of its run, reporting what it published: status 0.
    assert process.returncode in (-signal.SIGINT, 0), told
    assert 'Traceback' not in told and 'KeyboardInterrupt' not in told, told
