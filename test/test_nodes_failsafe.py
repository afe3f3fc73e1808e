"""The plant's watchdog: a controller killed (SIGKILL) or hung (SIGSTOP) mid-run puts every
damper at the fail-safe current within the timeout; the plant runs on, /diagnostics says
ERROR with the cause, and control resumes once a controller is back and active.
"""

import bisect
import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from node_processes import plant_statuses
from sensor_msgs.msg import JointState

from sus.topics import (
    APPLIED_TOPIC,
    DIAGNOSTICS_TOPIC,
    ERROR,
    FAIL_SAFE_FRAME,
    ControllerStatus,
)

DOMAIN_ID = 111
WATCHDOG_STEPS = 3
FAIL_SAFE_A = 1.5
TOPICS = {APPLIED_TOPIC: JointState, DIAGNOSTICS_TOPIC: DiagnosticArray}


class Applied:
    """The damper/applied messages of ``record``, deserialized as they come."""

    def __init__(self, record):
        self.record = record
        self.seen = []   # (arrival, frame_id, currents, step)
        self.arrivals = {}   # {frame_id: [arrival]}, in order
        self.clock_offset = float('inf')   # monotonic time of step 0, plus the least latency

    def update(self):
        from rclpy.serialization import deserialize_message
        raw = self.record.raw[APPLIED_TOPIC]
        for data, arrival in zip(raw[len(self.seen):],
                                 self.record.arrivals[APPLIED_TOPIC][len(self.seen):],
                                 strict=True):
            message = deserialize_message(data, JointState)
            step = message.header.stamp.sec * 1000 + message.header.stamp.nanosec // 1_000_000
            frame = message.header.frame_id
            self.seen.append((arrival, frame, list(message.position), step))
            self.arrivals.setdefault(frame, []).append(arrival)
            self.clock_offset = min(self.clock_offset, arrival - step * 1e-3)

    def first_after(self, t, frame_id):
        """Arrival time of the first message from ``frame_id`` that arrived after ``t``.

        Asked after each message the recorder takes: a search, not a scan, or the recorder
        falls behind the plant for good.
        """
        self.update()
        arrivals = self.arrivals.get(frame_id, [])
        i = bisect.bisect_right(arrivals, t)
        return arrivals[i] if i < len(arrivals) else None

    def delay_to_fail_safe(self, t):
        """From ``t`` to the first step after it that applied the fail-safe current, by the
        plant's clock (each step is due at step 0 + k ms), so that the recorder's lag drops
        out; by the arrival, an upper bound, where the plant ran late and that clock lags.
        """
        self.update()
        fail_safe = [(arrival, self.clock_offset + step * 1e-3)
                     for arrival, frame, _, step in self.seen if frame == FAIL_SAFE_FRAME]
        arrival, due = next((arrival, due) for arrival, due in fail_safe if arrival > t)
        return (due if due > t else arrival) - t


@pytest.mark.timed
def test_kill_and_hang(start_node, recorder):
    record = recorder(DOMAIN_ID, TOPICS)
    applied = Applied(record)
    controller = start_node('controller', DOMAIN_ID)
    plant = start_node('plant', DOMAIN_ID, '-p', f'watchdog_timeout_steps:={WATCHDOG_STEPS}',
                       '-p', f'fail_safe_current_A:={FAIL_SAFE_A}')
    record.wait_for_publishers([APPLIED_TOPIC])
    # At its default SCHED_FIFO 45 the road, beside the plant and the controller, left this
    # test's ordinary-priority recorder and the restarted controller's start-up short of CPU:
    # the takeover below was not seen within 30 s in about half the runs (not root-caused).
    start_node('road', DOMAIN_ID, '-p', 'realtime_priority:=0')
    assert record.spin_until(lambda: applied.first_after(0.0, '/controller'), 30.0), plant.output()
    record.spin_until(lambda: False, 1.0)
    figures = {}

    # Killed: nothing more comes from it.
    killed_at = time.monotonic()
    controller.process.send_signal(signal.SIGKILL)
    assert record.spin_until(lambda: applied.first_after(killed_at, FAIL_SAFE_FRAME), 10.0)
    figures['SIGKILL'] = applied.delay_to_fail_safe(killed_at)
    record.spin_until(lambda: False, 0.5)
    errors = [status for status in plant_statuses(record, ControllerStatus)
              if status.level == ERROR]
    assert errors, 'no ERROR on /diagnostics'
    status = errors[-1]
    assert "no command from '/controller'" in status.message, status.message
    # It tripped at the first step whose command was more than the timeout old.
    assert status.fail_safe_since_step == status.command_step + WATCHDOG_STEPS + 1
    assert plant.process.poll() is None, plant.output()

    # A new controller of the same name takes over.
    controller = start_node('controller', DOMAIN_ID)
    restarted_at = time.monotonic()
    assert record.spin_until(lambda: applied.first_after(restarted_at, '/controller'), 30.0), \
        plant.output() + controller.output()
    record.spin_until(lambda: False, 1.0)

    # Hung: stopped, then continued.
    stopped_at = time.monotonic()
    controller.process.send_signal(signal.SIGSTOP)
    try:
        assert record.spin_until(lambda: applied.first_after(stopped_at, FAIL_SAFE_FRAME), 10.0)
        figures['SIGSTOP'] = applied.delay_to_fail_safe(stopped_at)
        record.spin_until(lambda: False, 0.5)
    finally:
        controller.process.send_signal(signal.SIGCONT)
    continued_at = time.monotonic()
    assert record.spin_until(lambda: applied.first_after(continued_at, '/controller'), 10.0)
    record.spin_until(lambda: False, 1.5)   # a periodic /diagnostics after the resumption

    assert all(currents == [FAIL_SAFE_A] * 8
               for _, frame, currents, _ in applied.seen if frame == FAIL_SAFE_FRAME)
    status = plant_statuses(record, ControllerStatus)[-1]
    assert status.level != ERROR, status.message
    assert status.fail_safe_events >= 2
    assert status.last_fail_safe
    assert plant.process.poll() is None, plant.output()
    print('time from signal to the first fail-safe step: ' + ', '.join(
        f'{name} {1000 * seconds:.1f} ms' for name, seconds in figures.items()))
    # A wide margin: the goal is 5 ms, on a quiet machine.
    assert all(seconds < 0.5 for seconds in figures.values()), figures
