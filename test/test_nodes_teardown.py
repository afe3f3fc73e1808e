"""How a node ends: destroyed, it leaves the DDS graph at once (its participant goes with
it, not at exit), and a node that hangs while it ends exits anyway, saying where.

A participant left to the process's exit was deleted by Fast DDS while its listener thread
still ran, and glibc aborted the process on a corrupted heap now and then.
"""

import subprocess
import sys
import textwrap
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
