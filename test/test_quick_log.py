"""The loops' log (sus.nodes.quick_log.QuickLog): what rclpy's logger gives — the caller's
function, file and line, the logger's level, a throttle per call site — through rcutils."""

import subprocess
import sys

from node_processes import ros_environment

DOMAIN_ID = 195

PROBE = '''
import rclpy
from rclpy.logging import LoggingSeverity
from sus.nodes.quick_log import QuickLog

def the_callers_function(log):
    log.info('shown')

rclpy.init()
node = rclpy.create_node('quick_log_probe')
log = QuickLog(node.get_logger())
the_callers_function(log)
node.get_logger().set_level(LoggingSeverity.WARN)
log.info('below the level')
for k in range(3):
    log.warning(f'throttled {k}', throttle_duration_sec=60.0)
    log.error(f'every time {k}')
node.destroy_node()
rclpy.shutdown()
'''


def test_the_loops_log_names_its_caller_keeps_the_level_and_throttles_each_call_site(
        tmp_path):
    probe = tmp_path / 'probe.py'
    probe.write_text(PROBE)
    env = ros_environment(DOMAIN_ID)
    env['RCUTILS_CONSOLE_OUTPUT_FORMAT'] = \
        '{severity} {name} {function_name} {file_name}:{line_number} {message}'
    result = subprocess.run([sys.executable, str(probe)], env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stderr.splitlines() if 'quick_log_probe' in line]
    assert lines == [
        f'INFO quick_log_probe the_callers_function {probe}:7 shown',
        f'WARN quick_log_probe <module> {probe}:16 throttled 0',
        f'ERROR quick_log_probe <module> {probe}:17 every time 0',
        f'ERROR quick_log_probe <module> {probe}:17 every time 1',
        f'ERROR quick_log_probe <module> {probe}:17 every time 2',
    ], result.stderr
